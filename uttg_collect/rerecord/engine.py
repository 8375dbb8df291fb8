"""Run the shards on datatrove and merge them: locally (processes) or as a SLURM job array.

Local: ``LocalPipelineExecutor`` runs ``tasks`` tasks, ``workers`` at a time, in a thread of the launcher,
while the launcher's tqdm bar counts the episodes every task has finished (``work_dir/progress/``); then a
warm worker merges (with one worker, the launcher does it all itself). SLURM: one array job of ``tasks``
tasks and a merge job that waits for it; the command returns once they are submitted. Either way a re-run skips the finished tasks (datatrove's completion markers
and the shards' ``shard.json``) and, when the merged dataset is there, the merge.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from uttg_collect.distributed.executors import make_executor, run_with_progress, submit
from uttg_collect.distributed.progress import progress_total
from uttg_collect.rerecord.errors import MergeError, RerecordInputError
from uttg_collect.rerecord.plan import RerecordPlan
from uttg_collect.rerecord.shard import ShardSummary, load_summary
from uttg_collect.settings.engine import EngineSettings

logger = logging.getLogger(__name__)

PLAN_FILE = "plan.json"


def check_work_dir(plan: RerecordPlan) -> None:
    """The work dir belongs to this plan (a re-run resumes it) or is new; another plan's is refused."""
    work = Path(plan.work_dir)
    path = work / PLAN_FILE
    mine = json.loads(json.dumps(asdict(plan), default=str))
    if path.is_file():
        theirs = json.loads(path.read_text(encoding="utf-8"))
        if theirs != mine:
            changed = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
            raise RerecordInputError(
                f"{work} holds a re-record with other settings ({', '.join(changed)} differ); use the same "
                "flags to resume it, or delete it / choose another --dataset.root"
            )
        return
    from uttg_collect.dataset.episode_store import write_json

    work.mkdir(parents=True, exist_ok=True)
    write_json(path, mine)


@dataclass
class RunResult:
    root: Path | None
    shards: list[ShardSummary]
    merged_now: bool
    submitted: bool = False


def merged(plan: RerecordPlan) -> bool:
    from uttg_collect.dataset.episode_store import uttg_dir
    from uttg_collect.rerecord.merge import RERECORD_FILE

    return (uttg_dir(Path(plan.root)) / RERECORD_FILE).is_file()


def shard_summaries(plan: RerecordPlan) -> list[ShardSummary]:
    out = []
    for rank in range(plan.tasks):
        summary = load_summary(plan, rank)
        if summary is None:
            raise MergeError(f"shard {rank} is not finished ({plan.shard_root(rank)}); re-run the same command")
        out.append(summary)
    return out


def finish(plan: RerecordPlan) -> RunResult:
    """Merge the finished shards unless the merged dataset is there already."""
    from uttg_collect.rerecord.merge import merge_shards

    shards = shard_summaries(plan)
    if merged(plan):
        return RunResult(Path(plan.root), shards, merged_now=False)
    return RunResult(merge_shards(plan, shards), shards, merged_now=True)


def warm_up(engine: EngineSettings, tasks: int) -> bool:
    """With worker processes: start the warm forkserver now (call it as early as possible: it overlaps what
    the launcher does meanwhile, see :mod:`uttg_collect.distributed.warm`); True when it did."""
    if engine.executor != "local" or min(engine.parallel, tasks) < 2:
        return False
    from uttg_collect.distributed.threads import single_threaded_env
    from uttg_collect.distributed.warm import preload_in_forkserver

    with single_threaded_env():  # the forkserver and the workers it forks inherit them
        preload_in_forkserver()
    return True


def rerecord(plan: RerecordPlan, engine: EngineSettings, progress: bool = True) -> RunResult:
    """Re-record ``plan`` on ``engine`` (see module docstring)."""
    from uttg_collect.rerecord.datatrove_step import MergeStep, RerecordShardStep

    root = Path(plan.root)
    if root.exists() and (not root.is_dir() or any(root.iterdir())) and not merged(plan):
        raise RerecordInputError(
            f"--dataset.root {root} already exists and is not this re-record's result; choose another --dataset.root"
        )
    check_work_dir(plan)
    logs = Path(plan.work_dir) / "datatrove"
    # one math thread per task in worker processes (not in this one: 1 worker runs the task right here)
    in_workers = engine.executor == "slurm" or min(engine.parallel, plan.tasks) > 1
    shards = make_executor([RerecordShardStep(plan, in_workers)], plan.tasks, engine, logs / "shards")
    if engine.executor == "slurm":
        if all(load_summary(plan, rank) is not None for rank in range(plan.tasks)):
            return finish(plan)  # the jobs are done (the merge job may be too): summary, merge if needed
        submit(make_executor([MergeStep(plan)], 1, engine, logs / "merge", depends=shards))
        return RunResult(None, [], merged_now=False, submitted=True)
    started = time.perf_counter()
    if not warm_up(engine, plan.tasks):  # one worker: the task, then the merge, in this process
        run_with_progress(shards, len(plan.episodes), lambda: progress_total(plan.work_dir), "re-record", progress)
        return finish(plan)
    run_with_progress(shards, len(plan.episodes), lambda: progress_total(plan.work_dir), "re-record", progress)
    logger.info("all %d task(s) finished in %.1f s", plan.tasks, time.perf_counter() - started)
    if merged(plan):
        return RunResult(Path(plan.root), shard_summaries(plan), merged_now=False)
    # the merge in a warm worker too: this process never needs LeRobot's ~5 s of imports
    make_executor([MergeStep(plan)], 1, engine, logs / "merge", skip_completed=False, in_worker=True).run()
    return RunResult(Path(plan.root), shard_summaries(plan), merged_now=True)
