"""LeRobot v3 dataset writing with per-episode UTTG records and crash recovery.

- ``writer.DatasetRecorder``: create/resume a dataset, add frames, commit one episode at a time
- ``episode_store``: the storage layout of UTTG's per-episode metadata and raw input (read it here)
- ``recovery.repair``: bring a root back to its last complete episode after a crash
"""
