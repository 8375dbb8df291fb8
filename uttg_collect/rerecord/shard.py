"""One task's share of the source episodes into its own LeRobot dataset (``work_dir/shards/shard_NNNNN``).

A shard is finished when its ``shard.json`` exists (written last, atomically); a re-run returns it as it is.
A shard without it (a task killed half-way) is deleted and recorded again from its first episode. An episode
that cannot be read or whose recording raises is reported with its index, and the task goes on.
"""

from __future__ import annotations

import json
import logging
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uttg_collect.distributed.progress import write_progress
from uttg_collect.rerecord.episode import EpisodeRow
from uttg_collect.rerecord.plan import RerecordPlan

logger = logging.getLogger(__name__)

DONE_FILE = "shard.json"


@dataclass
class ShardSummary:
    rank: int
    root: str
    rows: list[EpisodeRow] = field(default_factory=list)
    wall_s: float = 0.0
    #: episodes in the shard's dataset (0: no dataset to merge)
    saved: int = 0
    frames: int = 0

    def to_json(self) -> dict[str, Any]:
        return {
            "rank": self.rank,
            "root": self.root,
            "wall_s": self.wall_s,
            "saved": self.saved,
            "frames": self.frames,
            "rows": [r.to_json() for r in self.rows],
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> ShardSummary:
        rows = [EpisodeRow(**r) for r in data.get("rows", [])]
        return cls(
            int(data["rank"]), str(data["root"]), rows, float(data["wall_s"]), int(data["saved"]), data["frames"]
        )


def done_path(plan: RerecordPlan, rank: int) -> Path:
    return plan.shard_root(rank).with_name(plan.shard_root(rank).name + "." + DONE_FILE)


def load_summary(plan: RerecordPlan, rank: int) -> ShardSummary | None:
    path = done_path(plan, rank)
    try:
        return ShardSummary.from_json(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError, KeyError, TypeError):
        return None


def rerecord_shard(plan: RerecordPlan, rank: int) -> ShardSummary:
    """Record task ``rank``'s episodes (see module docstring); returns the shard's summary."""
    finished = load_summary(plan, rank)
    if finished is not None:
        logger.info("shard %d is finished already (%s): skipped", rank, done_path(plan, rank))
        return finished
    from uttg_collect.dataset.episode_store import write_json
    from uttg_collect.dataset.errors import DatasetError
    from uttg_collect.dataset.writer import DatasetRecorder, DatasetSpec
    from uttg_collect.errors import UttgError
    from uttg_collect.kinematics import load_robot
    from uttg_collect.rerecord.episode import rerecord_episode
    from uttg_collect.rerecord.errors import SourceEpisodeError
    from uttg_collect.rerecord.inputs import open_input, prepared

    started = time.perf_counter()
    root = plan.shard_root(rank)
    if root.exists():
        shutil.rmtree(root)  # an unfinished shard: recorded again from scratch
    root.parent.mkdir(parents=True, exist_ok=True)
    summary = ShardSummary(rank, str(root))
    episodes = plan.shard(rank)
    write_progress(plan.work_dir, rank, 0)
    reader = open_input(plan.input)
    robot = load_robot(plan.robot)
    spec = DatasetSpec(
        repo_id=f"{plan.repo_id}_shard{rank:05d}",
        root=root,
        fps=plan.fps,
        robot_type=plan.robot,
        action_names=tuple(robot.action_names),
        cameras=plan.recorded_cameras,
        height=plan.height,
        width=plan.width,
        task=plan.task,
        video=True,
        vcodec=plan.vcodec,
        vpreset=plan.vpreset,
        encoder_threads=1,
    )
    recorder = DatasetRecorder(spec) if episodes else None
    try:
        if recorder is not None:
            recorder.record_session({"rerecord": {"rank": rank, "tasks": plan.tasks, "episodes": list(episodes)}})
        for done, index in enumerate(episodes, start=1):
            assert recorder is not None
            try:
                episode = prepared(reader.read(index), plan.input, plan.robot)
                row = rerecord_episode(plan, episode, recorder, rank)
            except DatasetError:
                raise  # the shard's dataset itself cannot be written: the task fails (and is re-run)
            except SourceEpisodeError as err:
                logger.error("%s", err)
                row = EpisodeRow(index, failed=True, error=err.detail)
            except (UttgError, ValueError, RuntimeError, OSError) as err:
                logger.error("source episode %d: re-recording failed: %s: %s", index, type(err).__name__, err)
                recorder.discard_episode()
                row = EpisodeRow(index, failed=True, error=f"{type(err).__name__}: {' '.join(str(err).split())}")
            summary.rows.append(row)
            write_progress(plan.work_dir, rank, done)
    finally:
        if recorder is not None:
            recorder.close()
            summary.saved, summary.frames = recorder.next_index, recorder.frames_total
    summary.wall_s = time.perf_counter() - started
    write_json(done_path(plan, rank), summary.to_json())
    return summary
