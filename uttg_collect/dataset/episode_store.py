"""UTTG's per-episode records next to the LeRobot files: enough to replay an episode from the same start and
to re-score it with any method later (``uttg-replay``, ``uttg-evaluate dataset``).

Layout of a dataset root (LeRobot v3 files untouched; ours under ``meta/uttg/``)::

    meta/info.json, stats.json, tasks.parquet, episodes/chunk-*/file-*.parquet     LeRobot metadata
    data/chunk-*/file-*.parquet                                                    frames (one file per episode)
    videos/observation.images.<camera>/chunk-*/file-*.mp4                          one video file per episode
    meta/uttg/session.json             how the dataset was recorded (appended to on every --resume)
    meta/uttg/commit.json              {"episodes": N, "frames": F}: what the last complete save left
    meta/uttg/backup/info.json, stats.json    LeRobot metadata as of that save (crash recovery)
    meta/uttg/episodes/episode_000007.json    per-episode metadata (keys below)
    meta/uttg/episodes/episode_000007.npz     raw time-stamped operator input and the command stream

``episode_NNNNNN.json`` (:class:`~uttg_collect.dataset.episode_meta.EpisodeMeta`) keys: ``schema`` ("uttg_collect.episode/1"), ``episode_index``, ``task``, ``robot``,
``env``, ``mode``, ``predict``, ``method`` (the ``uttg_collect.methods`` spec), ``clock`` ("sim"/"wall"),
``rates`` {input_hz (nominal), input_measured_hz, output_hz, dataset_fps}, ``limits`` {names, lower, upper,
velocity, acceleration, jerk} (the robot's, before the gripper planning margin), ``gripper_margin``,
``actuator_groups`` (action indices planned together), ``software`` {uttg_collect, git_commit, git_dirty,
packages} (see :mod:`uttg_collect.provenance`),
``scene`` (initial scene state: task, seed, object poses x y z qw qx qy qz — pass them to ``env.reset``),
``source`` (type and settings), ``outcome`` {success, max_reward, reason, frames, duration_s},
``metrics`` {mav, jerk_rms, latency_ms, tracking_error_mrad, max_error_mrad, limit_violations, ...},
``follower``, ``ik``, ``inputs``, ``timing`` {wall_s, realtime_factor, and for the wall clock tick lateness}.

``episode_NNNNNN.npz`` arrays (N input samples, M output ticks, F frames, A actions, E end effectors, G grippers):

- ``input_kind`` (): "joints" or "poses"; ``input_seq`` (N,) the source's sequence numbers
- ``input_stamp_raw`` (N,) the source's own stamps; ``input_stamp`` (N,) the same on the episode clock [s];
  ``input_arrival`` (N,) when each sample reached the pipeline [s]
- ``input_q`` (N, A) joint samples, or ``input_pose`` (N, E, 4, 4) TCP targets in the robot base frame and
  ``input_gripper`` (N, G) normalized grippers (rows of malformed samples are NaN)
- ``target_q`` (N, A) the joint target each sample became (after IK/mapping; NaN = rejected);
  ``target_status`` (N,) int8: -1 not pushed, 0 accepted, 1 clipped, 2 duplicate, 3 out of order, 4 too far in
  the future, 5 invalid; ``ik_pos_err_mm``, ``ik_rot_err_deg`` (N,)
- ``command_t`` (M,), ``command_q`` (M, A) float64 (float32 before 2026-12-17): the command sent at every
  output tick (after the output guard, grippers inside 0..1); ``command_late_s`` (M,) wall clock only: send time minus tick time
- ``frame_t`` (F,) time of each dataset frame (frame n of the episode is at ``frame_t[n]``)

Every file is written to a temporary name and renamed, so a record is either complete or absent.
"""

from __future__ import annotations

import io
import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uttg_collect.dataset.episode_meta import SCHEMA_NAME, VERSION, EpisodeMeta

SCHEMA = f"{SCHEMA_NAME}/{VERSION}"
UTTG_DIR = Path("meta") / "uttg"


def uttg_dir(root: Path) -> Path:
    return Path(root) / UTTG_DIR


def episode_paths(root: Path, index: int) -> tuple[Path, Path]:
    base = uttg_dir(root) / "episodes" / f"episode_{index:06d}"
    return base.with_suffix(".json"), base.with_suffix(".npz")


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float) and not np.isfinite(value):
        return None
    raise TypeError(f"{type(value).__name__} is not JSON serializable")


def _clean(value: Any) -> Any:
    """Replace NaN/inf floats (not valid JSON) by None, recursively."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file, fsync and rename (complete or absent)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_json(path: Path, content: dict) -> None:
    text = json.dumps(_clean(json.loads(json.dumps(content, default=_jsonable))), indent=2, allow_nan=False)
    write_atomic(path, text.encode("utf-8"))


def read_json(path: Path) -> dict:
    return json.loads(Path(path).read_text(encoding="utf-8"))


def write_episode_record(root: Path, index: int, meta: EpisodeMeta | dict, arrays: dict[str, np.ndarray]) -> None:
    """Store episode ``index``'s metadata and arrays (see module docstring)."""
    json_path, npz_path = episode_paths(root, index)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, allow_pickle=False, **arrays)  # read back with allow_pickle=False
    write_atomic(npz_path, buffer.getvalue())
    typed = meta if isinstance(meta, EpisodeMeta) else EpisodeMeta.from_json(meta)
    typed.episode_index = index
    write_json(json_path, typed.to_json())


@dataclass
class EpisodeRecord:
    index: int
    meta: dict
    arrays: dict[str, np.ndarray]


def load_episode_record(root: Path, index: int) -> EpisodeRecord:
    """Episode ``index``'s record; ``FileNotFoundError`` names the missing file."""
    json_path, npz_path = episode_paths(root, index)
    if not json_path.is_file():
        raise FileNotFoundError(f"{json_path} does not exist: episode {index} has no UTTG record in {root}")
    meta = EpisodeMeta.from_json(read_json(json_path)).to_json()
    with np.load(npz_path, allow_pickle=False) as npz:
        arrays = {key: npz[key] for key in npz.files}
    return EpisodeRecord(index=index, meta=meta, arrays=arrays)


def list_episode_records(root: Path) -> list[int]:
    folder = uttg_dir(root) / "episodes"
    if not folder.is_dir():
        return []
    return sorted(int(p.stem.split("_")[1]) for p in folder.glob("episode_*.json"))


def remove_records_from(root: Path, first: int) -> list[int]:
    """Delete the records of episodes ``>= first`` (they never made it into the dataset)."""
    removed = []
    folder = uttg_dir(root) / "episodes"
    for path in list(folder.glob("episode_*")) if folder.is_dir() else []:
        stem = path.name.split(".")[0]
        try:
            index = int(stem.split("_")[1])
        except (IndexError, ValueError):
            continue
        if index >= first:
            path.unlink(missing_ok=True)
            removed.append(index)
    for tmp in folder.glob("*.tmp") if folder.is_dir() else []:
        tmp.unlink(missing_ok=True)
    return sorted(set(removed))


# ---- commit point and backups --------------------------------------------------------------------------
def write_commit(root: Path, episodes: int, frames: int) -> None:
    """Record a complete save and back up LeRobot's info/stats as of it."""
    backup = uttg_dir(root) / "backup"
    backup.mkdir(parents=True, exist_ok=True)
    for name in ("info.json", "stats.json"):
        source = Path(root) / "meta" / name
        if source.is_file():
            write_atomic(backup / name, source.read_bytes())
    write_json(uttg_dir(root) / "commit.json", {"episodes": int(episodes), "frames": int(frames)})


def read_commit(root: Path) -> dict | None:
    path = uttg_dir(root) / "commit.json"
    try:
        return read_json(path)
    except (OSError, ValueError):
        return None


def append_session(root: Path, session: dict) -> None:
    """Add this run's configuration to ``session.json`` (a list of runs: first recording, then resumes)."""
    path = uttg_dir(root) / "session.json"
    runs: list = []
    if path.is_file():
        try:
            runs = read_json(path).get("runs", [])
        except (OSError, ValueError):
            runs = []
    runs.append(session)
    write_json(path, {"schema": "uttg_collect.session/1", "runs": runs})


def copy_backup_to_meta(root: Path, name: str) -> bool:
    source = uttg_dir(root) / "backup" / name
    if not source.is_file():
        return False
    shutil.copyfile(source, Path(root) / "meta" / name)
    return True
