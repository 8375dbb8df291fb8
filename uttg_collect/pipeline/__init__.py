"""Source -> (IK) -> predictor -> generator -> servo -> sim env -> recorder, on one of two clocks.

The only package that knows about time sources. ``command_pipeline`` is where timing and safety behaviour
live; two drivers run it: ``sim_driver`` (simulated clock: deterministic, as fast as the machine allows) and
``wall_driver`` (wall clock: input and servo threads, the planner in a child process).
``session.RecordingSession`` runs episodes into a dataset; ``rig.Rig`` builds what they run on.
"""
