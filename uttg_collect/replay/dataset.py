"""A recorded dataset opened for reading, one episode at a time.

LeRobot's own reader (``LeRobotDataset``) opens every data file of the root at once, so a single corrupt
parquet file makes the whole dataset unreadable. Here LeRobot's metadata (``LeRobotDatasetMetadata``) says
which file holds which episode, and each episode's frames are read from its file alone: a bad file costs
that episode and the error names it. The UTTG per-episode records (``meta/uttg/``, layout in
:mod:`uttg_collect.dataset.episode_store`) are read next to it by :mod:`.records`.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uttg_collect.dataset.features import ACTION, STATE
from uttg_collect.replay.errors import (
    RECORD_WRITER,
    EpisodeReadError,
    MissingFieldError,
    NotADatasetError,
    UnknownEpisodeError,
)

logger = logging.getLogger(__name__)

SUPPORTED_VERSION = "v3"


@dataclass(frozen=True)
class EpisodeFrames:
    """The LeRobot columns of one episode, ordered by frame index."""

    index: int
    timestamp: np.ndarray  # (F,) [s]
    state: np.ndarray  # (F, A) measured joints (observation.state)
    action: np.ndarray  # (F, A) commanded joints
    path: str  # data file, relative to the root


@dataclass(frozen=True)
class VideoSegment:
    """Where one camera's frames of one episode are: a file and a time range inside it."""

    key: str
    path: str  # relative to the root
    from_s: float
    to_s: float


def _read_info(root: Path) -> dict[str, Any]:
    if not root.is_dir():
        raise NotADatasetError(
            f"{root} does not exist or is not a directory; pass the dataset root that "
            "`uttg-record` printed (Dataset: ...)"
        )
    path = root / "meta" / "info.json"
    if not path.is_file():
        raise NotADatasetError(
            f"{root} is not a LeRobot dataset: {path} is missing. A dataset recorded by {RECORD_WRITER} has "
            "meta/info.json, meta/episodes/, data/ and meta/uttg/; record one with "
            "`uttg-record --dataset.root DIR`"
        )
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise NotADatasetError(
            f"{path} is not readable JSON ({err}); if the recording was interrupted, "
            f"repair it with `uttg-record --resume true --dataset.root {root}`"
        ) from err
    version = str(info.get("codebase_version", "?"))
    if not version.startswith(SUPPORTED_VERSION):
        raise NotADatasetError(
            f"{root} is a LeRobot {version} dataset; uttg-replay/uttg-evaluate read v3.0 only (convert it with "
            "`python -m lerobot.datasets.v30.convert_dataset_v21_to_v30`)"
        )
    features = info.get("features", {})
    for key in (STATE, ACTION):
        if key not in features:
            raise MissingFieldError(
                f"{root} has no {key!r} feature (it has {sorted(features)}); replay and "
                f"evaluation need both {STATE!r} and {ACTION!r}, as {RECORD_WRITER} writes"
            )
    return info


class RecordedDataset:
    """A LeRobot v3 root (see module docstring); raises :class:`NotADatasetError` when it is not one."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.info = _read_info(self.root)  # before LeRobot's import (5 s): a wrong path is told at once
        from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata

        self.repo_id = f"local/{self.root.resolve().name}"
        try:
            self.meta = LeRobotDatasetMetadata(self.repo_id, root=self.root)
        except Exception as err:  # parquet, hub-offline and schema errors: all "unreadable meta"
            raise NotADatasetError(
                f"cannot read the LeRobot metadata of {self.root} (meta/episodes/*.parquet, meta/tasks.parquet): "
                f"{type(err).__name__}: {err}. If the recording was interrupted, repair it with "
                f"`uttg-record --resume true --dataset.root {self.root}`"
            ) from err
        if self.meta.episodes is None or self.meta.total_episodes == 0:
            raise NotADatasetError(f"{self.root} has no saved episodes (meta/info.json: total_episodes = 0)")

    # ---- layout -----------------------------------------------------------------------------------------
    @property
    def fps(self) -> float:
        return float(self.meta.fps)

    @property
    def num_episodes(self) -> int:
        return int(self.meta.total_episodes)

    @property
    def action_names(self) -> tuple[str, ...]:
        names = self.info["features"][ACTION].get("names") or []
        return tuple(str(n) for n in names)

    @property
    def video_keys(self) -> list[str]:
        return list(self.meta.video_keys)

    @property
    def robot_type(self) -> str | None:
        return self.meta.robot_type

    def check_episode(self, index: int) -> None:
        if not 0 <= index < self.num_episodes:
            raise UnknownEpisodeError(
                f"episode {index} does not exist; {self.root} has episodes 0..{self.num_episodes - 1}"
            )

    def episode_length(self, index: int) -> int:
        self.check_episode(index)
        return int(self.meta.episodes[index]["length"])

    def data_file(self, index: int) -> str:
        self.check_episode(index)
        return str(self.meta.get_data_file_path(index))

    def video_segment(self, index: int, key: str) -> VideoSegment:
        self.check_episode(index)
        row = self.meta.episodes[index]
        return VideoSegment(
            key,
            str(self.meta.get_video_file_path(index, key)),
            float(row[f"videos/{key}/from_timestamp"]),
            float(row[f"videos/{key}/to_timestamp"]),
        )

    # ---- reading ----------------------------------------------------------------------------------------
    def read_frames(self, index: int) -> EpisodeFrames:
        """State and action of episode ``index``; :class:`EpisodeReadError` names an unreadable data file."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        rel = self.data_file(index)
        try:
            table = pq.read_table(
                self.root / rel,
                columns=["timestamp", "frame_index", "episode_index", STATE, ACTION],
                filters=[("episode_index", "==", index)],
            )
            order = np.argsort(np.asarray(table.column("frame_index").to_numpy()), kind="stable")
            timestamp = np.asarray(table.column("timestamp").to_numpy(), dtype=float)[order]
            state = np.asarray(table.column(STATE).to_pylist(), dtype=float)[order]
            action = np.asarray(table.column(ACTION).to_pylist(), dtype=float)[order]
        except (OSError, ValueError, KeyError, pa.ArrowException) as err:
            raise EpisodeReadError(
                index,
                rel,
                f"unreadable parquet ({type(err).__name__}: {err}); drop the "
                "episode (`uttg-evaluate dataset --drop-flagged`) or re-record it",
            ) from err
        expected = self.episode_length(index)
        if len(timestamp) != expected:
            raise EpisodeReadError(
                index,
                rel,
                f"has {len(timestamp)} frames of the episode, the metadata says "
                f"{expected}; the file or meta/episodes is damaged",
            )
        width = len(self.action_names) or action.shape[1]
        if state.shape != (expected, width) or action.shape != (expected, width):
            raise EpisodeReadError(
                index, rel, f"state/action shapes {state.shape}/{action.shape}, expected ({expected}, {width})"
            )
        return EpisodeFrames(index, timestamp, state, action, rel)

    def session_run(self, index: int) -> dict[str, Any]:
        """The ``meta/uttg/session.json`` run that recorded episode ``index`` ({} when unknown)."""
        path = self.root / "meta" / "uttg" / "session.json"
        try:
            runs = json.loads(path.read_text(encoding="utf-8")).get("runs", [])
        except (OSError, ValueError):
            return {}
        best: dict[str, Any] = {}
        for run in runs:
            if int(run.get("first_episode", 0)) <= index:
                best = run
        return best
