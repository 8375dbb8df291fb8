"""The datatrove pipeline steps: a re-record shard per task, and the merge (one task, after them on SLURM).

A step holds only the :class:`~uttg_collect.rerecord.plan.RerecordPlan` (pickled to each worker); each task
works out its own episodes from its rank. datatrove marks a task complete (``completions/NNNNN``) when its
step returns, and skips completed tasks on a re-run; the shard's own ``shard.json`` marks the same.
"""

from __future__ import annotations

from datatrove.data import DocumentsPipeline
from datatrove.pipeline.base import PipelineStep

from uttg_collect.rerecord.plan import RerecordPlan


class RerecordShardStep(PipelineStep):
    name = "re-record shard"
    type = "UTTG"

    def __init__(self, plan: RerecordPlan, limit_threads: bool = True) -> None:
        super().__init__()
        self.plan = plan
        #: a worker process: one math thread (so N workers use N cores)
        self.limit_threads = limit_threads

    def run(self, data: DocumentsPipeline = None, rank: int = 0, world_size: int = 1) -> DocumentsPipeline:
        from uttg_collect.distributed.threads import single_threaded
        from uttg_collect.rerecord.shard import rerecord_shard

        if self.limit_threads:
            single_threaded()
        summary = rerecord_shard(self.plan, rank)
        for row in summary.rows:
            self.stat_update("failed" if row.failed else ("flagged" if row.flags else "done"))
        yield from ()


class MergeStep(PipelineStep):
    """SLURM: the merge as a job of its own that waits for the shards' array job."""

    name = "merge shards"
    type = "UTTG"

    def __init__(self, plan: RerecordPlan) -> None:
        super().__init__()
        self.plan = plan

    def run(self, data: DocumentsPipeline = None, rank: int = 0, world_size: int = 1) -> DocumentsPipeline:
        from uttg_collect.rerecord.engine import finish

        finish(self.plan)
        yield from ()
