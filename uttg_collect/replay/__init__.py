"""Re-execute and audit recorded datasets: ``uttg-replay`` and ``uttg-evaluate dataset``.

- :mod:`.dataset`: open a LeRobot v3 root written by ``uttg-record`` and read one episode at a time, so a
  corrupt file costs one episode, not the whole evaluation
- :mod:`.replay_episode`: re-run an episode in its sim from its initial scene (recorded actions, the stored
  command stream, or the raw operator input through any method and rate) and measure the deviation
- :mod:`.dataset_report`: per-episode quality figures, outlier flags, ``report.md``/``report.json``/PNGs
- :mod:`.filtered_copy`: a copy without the flagged episodes (LeRobot's ``delete_episodes``)
"""
