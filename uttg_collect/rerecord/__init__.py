"""Re-record whole datasets: every source episode's operator input through the recording pipeline again.

- :mod:`.plan`: what to re-record and how (resolved settings, the episode shards)
- :mod:`.inputs`: the operator input of one source episode (.npz stream, UTTG records, a plain ``action`` column)
- :mod:`.retarget`: joint input of another robot -> its FK -> TCP poses for the target robot's IK
- :mod:`.episode`: one source episode -> one new episode, through ``run_episode`` and the dataset writer
- :mod:`.shard`: one task's share of the episodes into its own LeRobot dataset (resumable, atomic marker)
- :mod:`.merge`: the shards -> one dataset with LeRobot's ``aggregate_datasets``, plus the UTTG records
- :mod:`.datatrove_step`, :mod:`.engine`: the shards on datatrove (local processes or SLURM; the executors
  themselves are in :mod:`uttg_collect.distributed`)
- :mod:`.summary`: the end-of-run table
- :mod:`.compare`: frame-for-frame equality of two datasets (the sharding check)
"""
