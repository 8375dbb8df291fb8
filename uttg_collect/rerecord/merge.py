"""The shards -> one LeRobot dataset: LeRobot's own ``aggregate_datasets``, then the UTTG records renumbered.

``aggregate_datasets`` merges the LeRobot files (data, videos, episode metadata, stats) in shard order; it
knows nothing of ``meta/uttg/``, so each shard's episode records are copied here under their new index,
with one ``session.json`` run describing the re-record and ``rerecord.json`` mapping every new episode to
its source episode (and listing the flagged and failed ones). The merge is built beside the output and
renamed into place, then checked to load with ``LeRobotDataset``.
"""

from __future__ import annotations

import json
import logging
import shutil
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from uttg_collect.rerecord.errors import MergeError
from uttg_collect.rerecord.plan import RerecordPlan
from uttg_collect.rerecord.shard import ShardSummary

logger = logging.getLogger(__name__)

RERECORD_FILE = "rerecord.json"


def _copy_records(shard: ShardSummary, root: Path, offset: int) -> None:
    from uttg_collect.dataset.episode_store import episode_paths, read_json, write_atomic, write_json

    for i in range(shard.saved):
        src_json, src_npz = episode_paths(Path(shard.root), i)
        dst_json, dst_npz = episode_paths(root, offset + i)
        meta = read_json(src_json)
        meta["episode_index"] = offset + i
        write_atomic(dst_npz, src_npz.read_bytes())
        write_json(dst_json, meta)


def _session(plan: RerecordPlan) -> dict[str, Any]:
    """One ``session.json`` run, in the keys ``uttg-replay``/``uttg-evaluate`` read back."""
    return {
        "started": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "first_episode": 0,
        "config": {
            "robot": plan.robot,
            "env": plan.env,
            "source": {"type": "rerecord", **plan.input.describe()},
            "generator": json.loads(json.dumps(asdict(plan.generator), default=str)),
            "ik": asdict(plan.ik),
            "sim": {"seed": plan.seed, "geom_groups": list(plan.geom_groups) if plan.geom_groups else None},
            "dataset": {"fps": plan.fps, "episode_time_s": plan.episode_time_s, "video": plan.video},
        },
        "rerecord": {"tasks": plan.tasks, "source_episodes": list(plan.episodes)},
    }


def provenance(plan: RerecordPlan, shards: list[ShardSummary]) -> dict[str, Any]:
    """``rerecord.json``: new episode -> source episode, flags, failures (in source order)."""
    episodes, failed, flagged = [], [], {}
    index = 0
    for shard in sorted(shards, key=lambda s: s.rank):
        for row in shard.rows:
            if row.failed or row.shard_index is None:
                failed.append({"source_episode": row.source_index, "error": row.error})
                continue
            episodes.append({"episode": index, "source_episode": row.source_index, "label": row.label})
            if row.flags:
                flagged[str(index)] = row.flags
            index += 1
    return {
        "schema": "uttg_collect.rerecord/1",
        "input": plan.input.describe(),
        "robot": plan.robot,
        "env": plan.env,
        "seed": plan.seed,
        "episodes": episodes,
        "flagged": flagged,
        "failed": failed,
    }


def merge_shards(plan: RerecordPlan, shards: list[ShardSummary]) -> Path:
    """Merge ``shards`` into ``plan.root`` (see module docstring); :class:`MergeError` on any failure."""
    from lerobot.datasets.aggregate import aggregate_datasets

    from uttg_collect.dataset.episode_store import append_session, uttg_dir, write_commit, write_json

    full = [s for s in sorted(shards, key=lambda s: s.rank) if s.saved > 0]
    if not full:
        raise MergeError("no episode was re-recorded: nothing to merge (see the failures above)")
    root = Path(plan.root)
    tmp = Path(plan.work_dir) / "merged.tmp"
    if tmp.exists():
        shutil.rmtree(tmp)
    try:
        aggregate_datasets(
            repo_ids=[f"{plan.repo_id}_shard{s.rank:05d}" for s in full],
            aggr_repo_id=plan.repo_id,
            roots=[Path(s.root) for s in full],
            aggr_root=tmp,
        )
    except Exception as err:  # LeRobot's own errors, any of them: the merge failed
        raise MergeError(f"aggregate_datasets failed: {type(err).__name__}: {err}") from err
    offset = 0
    for shard in full:
        _copy_records(shard, tmp, offset)
        offset += shard.saved
    append_session(tmp, _session(plan))
    write_json(uttg_dir(tmp) / RERECORD_FILE, provenance(plan, shards))
    write_commit(tmp, offset, sum(s.frames for s in full))
    if root.exists():
        if any(root.iterdir()):
            raise MergeError(f"{root} exists and is not empty: the merged dataset is left at {tmp}")
        root.rmdir()
    root.parent.mkdir(parents=True, exist_ok=True)
    tmp.rename(root)
    check_loads(plan.repo_id, root, offset)
    return root


def check_loads(repo_id: str, root: Path, episodes: int) -> None:
    """``LeRobotDataset`` opens ``root`` and sees ``episodes`` episodes, else :class:`MergeError`."""
    try:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        ds = LeRobotDataset(repo_id, root=root, video_backend="pyav")
        loaded = ds.meta.total_episodes
        if len(ds) > 0:
            ds[len(ds) - 1]  # the last frame decodes (its video too)
    except Exception as err:  # noqa: BLE001 - any failure means: it does not load
        raise MergeError(f"the merged dataset {root} does not load with LeRobotDataset: {type(err).__name__}: {err}")
    if loaded != episodes:
        raise MergeError(f"the merged dataset {root} has {loaded} episodes, expected {episodes}")
