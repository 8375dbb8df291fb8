"""Bring a dataset root back to its last complete episode after a crash (SIGKILL, power loss, disk full).

Why it works: the recorder closes every LeRobot file after each episode and reopens the dataset for the next
(:mod:`writer`), so each saved episode owns its own data, video and episode-metadata files, and
``meta/uttg/commit.json`` says how many episodes the last complete save left. A crash can only leave debris
of the episode being recorded or saved: temporary frames and videos, a parquet file without footer, an
``info.json``/``stats.json`` already counting it. Repair keeps the longest run of episodes 0..K-1 whose
metadata, data and video files are all readable (and not beyond the commit), deletes everything else, and
rewrites ``info.json``/``stats.json`` for those K episodes. It is idempotent and a no-op on a clean root.
"""

from __future__ import annotations

import json
import logging
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from uttg_collect.dataset.episode_store import (
    copy_backup_to_meta,
    read_commit,
    remove_records_from,
    uttg_dir,
    write_commit,
)
from uttg_collect.dataset.errors import DatasetRecoveryError

logger = logging.getLogger(__name__)


@dataclass
class RepairReport:
    root: Path
    episodes: int = 0
    frames: int = 0
    removed: list[str] = field(default_factory=list)
    dropped_episodes: list[int] = field(default_factory=list)
    rewrote_info: bool = False

    @property
    def changed(self) -> bool:
        return bool(self.removed or self.dropped_episodes or self.rewrote_info)

    def summary(self) -> str:
        if not self.changed:
            return f"{self.root}: clean, {self.episodes} episode(s), {self.frames} frame(s)"
        return (
            f"{self.root}: repaired to {self.episodes} episode(s), {self.frames} frame(s); dropped episodes "
            f"{self.dropped_episodes or 'none'}; removed {len(self.removed)} file(s)"
        )


def _load_info(root: Path, report: RepairReport) -> dict:
    path = root / "meta" / "info.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        if copy_backup_to_meta(root, "info.json"):
            logger.warning("%s was unreadable; restored it from the last complete save", path)
            report.rewrote_info = True
            return json.loads(path.read_text(encoding="utf-8"))
    raise DatasetRecoveryError(
        f"{path} is missing or unreadable and there is no backup: {root} is not a "
        "recoverable dataset (delete it or choose another --dataset.root)"
    )


def _episode_rows(root: Path, report: RepairReport) -> tuple[dict[int, dict], dict[int, Path]]:
    rows: dict[int, dict] = {}
    where: dict[int, Path] = {}
    for path in sorted((root / "meta" / "episodes").glob("chunk-*/file-*.parquet")):
        try:
            table = pq.read_table(path)
        except Exception:  # noqa: BLE001 - pyarrow raises several types for a torn file
            _remove(path, root, report)
            continue
        for row in table.to_pylist():
            rows[int(row["episode_index"])] = row
            where[int(row["episode_index"])] = path
    return rows, where


def _remove(path: Path, root: Path, report: RepairReport) -> None:
    if path.is_dir():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)
    report.removed.append(str(path.relative_to(root)))


def _readable_parquet(path: Path) -> bool:
    try:
        pq.read_metadata(path)
        return True
    except Exception:  # noqa: BLE001
        return False


def _readable_json(path: Path) -> bool:
    try:
        json.loads(path.read_text(encoding="utf-8"))
        return True
    except (OSError, ValueError):
        return False


def _data_path(info: dict, row: dict) -> str:
    return info["data_path"].format(chunk_index=row["data/chunk_index"], file_index=row["data/file_index"])


def _video_path(info: dict, key: str, row: dict) -> str:
    return info["video_path"].format(
        video_key=key, chunk_index=row[f"videos/{key}/chunk_index"], file_index=row[f"videos/{key}/file_index"]
    )


def _episode_ok(root: Path, info: dict, row: dict, video_keys: list[str]) -> bool:
    if not _readable_parquet(root / _data_path(info, row)):
        return False
    for key in video_keys:
        if f"videos/{key}/chunk_index" not in row or row[f"videos/{key}/chunk_index"] is None:
            return False
        video = root / _video_path(info, key, row)
        if not video.is_file() or video.stat().st_size == 0:
            return False
    return True


def _aggregate_stats(rows: list[dict]) -> dict | None:
    from lerobot.datasets.compute_stats import aggregate_stats

    per_episode = []
    for row in rows:
        stats: dict[str, dict[str, np.ndarray]] = {}
        for key, value in row.items():
            if key.startswith("stats/") and value is not None:
                feature, stat = key[len("stats/") :].rsplit("/", 1)
                stats.setdefault(feature, {})[stat] = np.asarray(value)
        per_episode.append(stats)
    return aggregate_stats(per_episode) if per_episode else None


def repair(root: str | Path) -> RepairReport:
    """Repair ``root`` in place (see module docstring); returns what was done."""
    root = Path(root)
    report = RepairReport(root=root)
    info = _load_info(root, report)
    features = info.get("features", {})
    video_keys = [k for k, ft in features.items() if ft.get("dtype") == "video"]

    # debris of the interrupted episode: temporary frames and streaming-encoder videos
    for path in [root / "images", *root.glob("tmp*")]:
        if path.exists():
            _remove(path, root, report)

    rows, row_files = _episode_rows(root, report)
    commit = read_commit(root)
    limit = commit["episodes"] if commit else None
    kept: list[dict] = []
    while len(kept) in rows and (limit is None or len(kept) < limit):
        row = rows[len(kept)]
        if not _episode_ok(root, info, row, video_keys):
            break
        kept.append(row)
    count = len(kept)
    report.dropped_episodes = sorted(i for i in rows if i >= count)

    # episode-metadata files holding dropped episodes: rewrite them with the kept rows only
    for path in sorted({row_files[i] for i in report.dropped_episodes}):
        keep = [r for r in pq.read_table(path).to_pylist() if int(r["episode_index"]) < count]
        if keep:
            import pyarrow as pa

            pq.write_table(pa.Table.from_pylist(keep, schema=pq.read_schema(path)), path)
        else:
            _remove(path, root, report)

    referenced = {_data_path(info, r) for r in kept} | {_video_path(info, k, r) for r in kept for k in video_keys}
    for path in [*root.glob("data/chunk-*/*.parquet"), *root.glob("videos/*/chunk-*/*.mp4")]:
        if str(path.relative_to(root)) not in referenced:
            _remove(path, root, report)

    frames = int(sum(int(r["length"]) for r in kept))
    totals = {"total_episodes": count, "total_frames": frames, "splits": {"train": f"0:{count}"} if count else {}}
    tasks_path = root / "meta" / "tasks.parquet"
    if tasks_path.is_file() and _readable_parquet(tasks_path):
        totals["total_tasks"] = pq.read_metadata(tasks_path).num_rows
    if any(info.get(key) != value for key, value in totals.items()):
        info.update(totals)
        (root / "meta" / "info.json").write_text(json.dumps(info, indent=4), encoding="utf-8")
        report.rewrote_info = True

    stats_path = root / "meta" / "stats.json"
    if count == 0:
        stats_path.unlink(missing_ok=True)
    elif report.changed or not _readable_json(stats_path):
        if not (commit and commit["episodes"] == count and copy_backup_to_meta(root, "stats.json")):
            from lerobot.datasets.io_utils import write_stats

            write_stats(_aggregate_stats(kept), root)
        report.rewrote_info = True

    for index in remove_records_from(root, count):
        report.removed.append(f"{uttg_dir(root).relative_to(root)}/episodes/episode_{index:06d}.*")
    write_commit(root, count, frames)
    report.episodes, report.frames = count, frames
    if report.changed:
        logger.warning(report.summary())
    return report
