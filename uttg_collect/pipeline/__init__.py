"""Source -> (IK) -> predictor -> generator -> servo -> sim env -> recorder, on one of two clocks.

The only package that knows about time sources: ``sim_loop`` (simulated clock: deterministic, as fast as the
machine allows) and ``live_loop`` (wall clock: input, planner, servo and frame threads, watchdog).
``session.RecordingSession`` runs episodes into a dataset; ``rig.Rig`` builds what they run on.
"""
