"""``uttg-evaluate dataset --workers N`` / ``--executor slurm``: the episodes' figures as datatrove tasks.

Each task evaluates a contiguous block of episodes into ``<out>/shards/`` (resumable: finished tasks are
skipped); the launcher flags the merged list and builds the same report as the one-process evaluation.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict
from pathlib import Path

from uttg_collect.replay.dataset import RecordedDataset
from uttg_collect.replay.dataset_report import DatasetReport, build_report
from uttg_collect.replay.evaluate_step import EvaluateJob, EvaluateShardStep, load_shard
from uttg_collect.replay.outliers import FlagRules
from uttg_collect.settings.engine import EngineSettings


def _job(dataset: RecordedDataset, engine: EngineSettings, check_videos: bool, work_dir: Path) -> EvaluateJob:
    """The job; a work dir left by another job (other dataset, tasks, video check) is cleared."""
    job = EvaluateJob(
        str(Path(dataset.root).resolve()),
        dataset.num_episodes,
        engine.task_count(dataset.num_episodes),
        check_videos,
        str(work_dir),
    )
    marker = work_dir / "job.json"
    mine = json.dumps(asdict(job), sort_keys=True)
    if marker.is_file() and marker.read_text(encoding="utf-8") != mine:
        shutil.rmtree(work_dir)
    work_dir.mkdir(parents=True, exist_ok=True)
    marker.write_text(mine, encoding="utf-8")
    return job


def evaluate_dataset_sharded(
    dataset: RecordedDataset,
    rules: FlagRules,
    engine: EngineSettings,
    work_dir: Path,
    check_videos: bool = True,
    progress: bool = False,
) -> DatasetReport | None:
    """The report, or None when the tasks were submitted to SLURM and are not finished yet."""
    from uttg_collect.distributed.executors import make_executor, run_with_progress, submit
    from uttg_collect.distributed.progress import progress_total
    from uttg_collect.distributed.threads import single_threaded_env

    job = _job(dataset, engine, check_videos, work_dir)
    shards = [load_shard(job, rank) for rank in range(job.tasks)]
    if any(s is None for s in shards):
        in_workers = engine.executor == "slurm" or min(engine.parallel, job.tasks) > 1
        executor = make_executor([EvaluateShardStep(job, in_workers)], job.tasks, engine, work_dir / "datatrove")
        if engine.executor == "slurm":
            submit(executor)
            return None
        if in_workers:
            from uttg_collect.distributed.warm import preload_in_forkserver

            with single_threaded_env():  # the forkserver and the workers it forks inherit them
                preload_in_forkserver()
        run_with_progress(executor, job.num_episodes, lambda: progress_total(work_dir), "evaluate", progress)
        shards = [load_shard(job, rank) for rank in range(job.tasks)]
    episodes, notes = [], set()
    for rank, shard in enumerate(shards):
        if shard is None:
            raise RuntimeError(f"evaluation task {rank} left no result in {job.shard_file(rank)}")
        episodes += shard[0]
        notes |= shard[1]
    return build_report(dataset, episodes, rules, check_videos, notes)
