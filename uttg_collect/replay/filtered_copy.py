"""A copy of a dataset without some episodes: LeRobot's ``delete_episodes`` plus the UTTG records, re-indexed.

LeRobot's tool copies data, videos and episode metadata (re-encoding only videos that mix kept and dropped
episodes) and recomputes the stats; it knows nothing of ``meta/uttg/``, so the per-episode records are copied
here under their new indices (each noting where it came from), with the session log and commit point, so the
copy can be replayed, evaluated and resumed like the original. The copy is then loaded with
``LeRobotDataset`` and one frame (with its video images) is decoded to prove it is usable.
"""

from __future__ import annotations

import logging
import shutil
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

from uttg_collect.dataset.episode_store import (
    append_session,
    episode_paths,
    read_json,
    uttg_dir,
    write_commit,
    write_json,
)
from uttg_collect.replay.dataset import RecordedDataset
from uttg_collect.replay.errors import ReplayError

logger = logging.getLogger(__name__)


class FilteredCopyError(ReplayError, ValueError):
    """The filtered copy cannot be written (nothing to drop, everything dropped, output exists, load failed)."""


@dataclass(frozen=True)
class FilteredCopy:
    root: Path
    episode_map: dict[int, int]  # old index -> new index
    dropped: list[int]
    frames: int


def _source(dataset: RecordedDataset) -> object:
    """The source as ``delete_episodes`` wants it: a ``LeRobotDataset``, or - when a dropped episode's data file
    is unreadable and LeRobot cannot open the whole root - a metadata-only stand-in (the tool reads only the
    kept episodes' files and these attributes)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    try:
        return LeRobotDataset(dataset.repo_id, root=dataset.root, video_backend="pyav")
    except Exception as err:  # noqa: BLE001 - any unreadable file: fall back to the metadata view
        logger.warning(
            "LeRobot cannot open all of %s (%s: %s); copying from its metadata instead",
            dataset.root,
            type(err).__name__,
            err,
        )
        return SimpleNamespace(
            meta=dataset.meta,
            root=dataset.root,
            repo_id=dataset.repo_id,
            image_transforms=None,
            delta_timestamps=None,
            tolerance_s=1e-4,
        )


def _copy_records(src: Path, dst: Path, episode_map: dict[int, int], dropped: list[int]) -> None:
    for old, new in episode_map.items():
        src_json, src_npz = episode_paths(src, old)
        if not src_json.is_file():
            continue
        dst_json, dst_npz = episode_paths(dst, new)
        meta = read_json(src_json)
        meta.update(episode_index=new, filtered_from={"root": str(src), "episode_index": old})
        write_json(dst_json, meta)
        if src_npz.is_file():
            shutil.copyfile(src_npz, dst_npz)
    session = uttg_dir(src) / "session.json"
    if session.is_file():
        shutil.copyfile(session, uttg_dir(dst) / "session.json")
    append_session(
        dst,
        {
            "filtered_copy": {
                "from": str(src),
                "dropped": dropped,
                "episode_map": {str(k): v for k, v in episode_map.items()},
            }
        },
    )


def verify_loads(root: Path, repo_id: str, episodes: int) -> int:
    """Load ``root`` with ``LeRobotDataset`` and decode its first frame; returns the number of frames."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    try:
        loaded = LeRobotDataset(repo_id, root=root, video_backend="pyav")
        if loaded.num_episodes != episodes:
            raise FilteredCopyError(f"the copy at {root} has {loaded.num_episodes} episodes, expected {episodes}")
        loaded[0]
        loaded[len(loaded) - 1]
    except FilteredCopyError:
        raise
    except Exception as err:  # whatever LeRobot raises, the copy is not usable
        raise FilteredCopyError(
            f"the filtered copy at {root} does not load with LeRobotDataset ({type(err).__name__}: {err})"
        ) from err
    return len(loaded)


def write_filtered_copy(dataset: RecordedDataset, drop: list[int], out_root: str | Path) -> FilteredCopy:
    """Copy ``dataset`` to ``out_root`` without the episodes in ``drop`` (see module docstring)."""
    from lerobot.datasets.dataset_tools import delete_episodes

    out_root = Path(out_root)
    drop = sorted(set(drop))
    if not drop:
        raise FilteredCopyError("no episode is flagged: nothing to drop, no copy written")
    keep = [i for i in range(dataset.num_episodes) if i not in drop]
    if not keep:
        raise FilteredCopyError(
            f"every episode of {dataset.root} is flagged; a copy without them would be empty "
            "(use --keep-failed or a higher --z-threshold to flag fewer)"
        )
    if out_root.resolve() == dataset.root.resolve():
        raise FilteredCopyError("--drop-flagged must name a new root, not the dataset itself")
    if out_root.exists() and any(out_root.iterdir()):
        raise FilteredCopyError(f"{out_root} already exists and is not empty; choose another --drop-flagged root")
    if out_root.exists():
        out_root.rmdir()  # LeRobot creates the root itself
    repo_id = f"local/{out_root.name}"
    delete_episodes(_source(dataset), drop, output_dir=out_root, repo_id=repo_id)
    episode_map = {old: new for new, old in enumerate(keep)}
    _copy_records(dataset.root, out_root, episode_map, drop)
    frames = verify_loads(out_root, repo_id, len(keep))
    write_commit(out_root, len(keep), frames)
    logger.info("wrote %s: %d episode(s), %d frame(s), without episodes %s", out_root, len(keep), frames, drop)
    return FilteredCopy(out_root, episode_map, drop, frames)
