"""The datatrove step of a sharded ``uttg-evaluate dataset``: one task's episodes' figures, pickled.

Flags are not decided here: their robust scales need every episode, so the launcher flags the merged list
(and a re-run with other ``--z-threshold`` reuses the finished shards).
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass
from pathlib import Path

from datatrove.data import DocumentsPipeline
from datatrove.pipeline.base import PipelineStep


@dataclass(frozen=True)
class EvaluateJob:
    root: str
    num_episodes: int
    tasks: int
    check_videos: bool
    work_dir: str

    def shard(self, rank: int) -> range:
        n = self.num_episodes
        return range(rank * n // self.tasks, (rank + 1) * n // self.tasks)

    def shard_file(self, rank: int) -> Path:
        return Path(self.work_dir) / "shards" / f"shard_{rank:05d}.pkl"


def evaluate_shard(job: EvaluateJob, rank: int) -> None:
    from uttg_collect.dataset.episode_store import write_atomic
    from uttg_collect.distributed.progress import write_progress
    from uttg_collect.replay.dataset import RecordedDataset
    from uttg_collect.replay.dataset_report import episode_qualities

    if job.shard_file(rank).is_file():
        return
    notes: set[str] = set()
    dataset = RecordedDataset(job.root)
    episodes = []
    for done, index in enumerate(job.shard(rank), start=1):
        episodes += episode_qualities(dataset, [index], job.check_videos, notes)
        write_progress(job.work_dir, rank, done)
    write_atomic(job.shard_file(rank), pickle.dumps((episodes, notes)))


def load_shard(job: EvaluateJob, rank: int):
    """``(episodes, notes)`` of a finished shard, or None."""
    try:
        return pickle.loads(job.shard_file(rank).read_bytes())
    except (OSError, pickle.UnpicklingError, EOFError):
        return None


class EvaluateShardStep(PipelineStep):
    name = "evaluate episodes"
    type = "UTTG"

    def __init__(self, job: EvaluateJob, limit_threads: bool = True) -> None:
        super().__init__()
        self.job = job
        #: a worker process: one math thread (so N workers use N cores)
        self.limit_threads = limit_threads

    def run(self, data: DocumentsPipeline = None, rank: int = 0, world_size: int = 1) -> DocumentsPipeline:
        from uttg_collect.distributed.threads import single_threaded

        if self.limit_threads:
            single_threaded()
        evaluate_shard(self.job, rank)
        yield from ()
