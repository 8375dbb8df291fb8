"""The operator input of one source episode, read on its own so a damaged episode costs only itself.

- ``.npz`` stream (``action``, ``timestamp`` [, ``episode_index``, ``episodes``, ``initial_<object>_pose``]):
  each episode's joints as samples at their stamps, with its initial scene when the file has it.
- A dataset recorded by ``uttg-record`` (``meta/uttg/`` records): the raw operator input as it arrived
  (joints or TCP poses, stamps and arrival times), the recorded initial scene.
- A plain LeRobot dataset (no UTTG record for an episode): its ``action`` column as joint samples at the
  dataset's fps, the scene drawn from the seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from uttg_collect.replay.recorded_input import InputRows, recorded_rows, resample_rows
from uttg_collect.rerecord.errors import RerecordInputError, SourceEpisodeError
from uttg_collect.rerecord.plan import InputSpec


@dataclass(frozen=True)
class InputEpisode:
    index: int  # source episode index (0-based position in the input)
    label: str
    rows: InputRows
    rate_hz: float  # the input's nominal rate (the generator's input period)
    #: the episode ends when the input does (a recorded stream) rather than at the time cap
    finishes: bool
    scene: dict[str, np.ndarray] | None = None
    #: what the input was: kind, file or dataset, robot, recorded method (the new episode's provenance)
    origin: dict[str, Any] = field(default_factory=dict)


class InputReader(Protocol):
    def __len__(self) -> int: ...

    def read(self, index: int) -> InputEpisode: ...

    def describe(self) -> dict[str, Any]: ...


def _joint_rows(times: np.ndarray, values: np.ndarray) -> InputRows:
    stamps = np.asarray(times, dtype=float)
    return InputRows("joints", stamps, stamps.copy(), q=np.asarray(values, dtype=float))


def _rate(stamps: np.ndarray, fallback: float | None = None) -> float:
    if len(stamps) > 1:
        step = float(np.median(np.diff(stamps)))
        if step > 0:
            return 1.0 / step
    if fallback:
        return float(fallback)
    raise ValueError("fewer than 2 input samples: no input rate")


class NpzReader:
    """An ``.npz`` joint stream (read whole: one file, one failure)."""

    def __init__(self, path: str | Path) -> None:
        from uttg_collect.sources.base import SourceStartError
        from uttg_collect.sources.recordings import load_npz

        self.path = Path(path)
        if not self.path.is_file():
            raise RerecordInputError(f"--input.path {path}: no such file")
        try:
            self.episodes = load_npz(self.path)
        except (SourceStartError, OSError, ValueError, KeyError) as err:
            raise RerecordInputError(f"--input.path {path}: {' '.join(str(err).split())}") from err
        if not self.episodes:
            raise RerecordInputError(f"--input.path {path}: no episodes")

    def __len__(self) -> int:
        return len(self.episodes)

    def read(self, index: int) -> InputEpisode:
        ep = self.episodes[index]
        try:
            rate = _rate(ep.times)
        except ValueError as err:
            raise SourceEpisodeError(index, f"{ep.label}: {err}") from err
        return InputEpisode(
            index,
            ep.label,
            _joint_rows(ep.times, ep.values),
            rate,
            finishes=True,
            scene=ep.scene,
            origin={"kind": "npz", "path": str(self.path), "label": ep.label, "input": "action"},
        )

    def describe(self) -> dict[str, Any]:
        return {"kind": "npz", "path": str(self.path), "episodes": len(self)}


def dataset_root(spec: InputSpec) -> Path:
    """The local root of ``spec``'s dataset: ``root``, else LeRobot's cache (``HF_LEROBOT_HOME/repo_id``),
    fetched from the Hub when missing there (metadata and data, no videos)."""
    if spec.root:
        return Path(spec.root).expanduser()
    from lerobot.utils.constants import HF_LEROBOT_HOME

    root = Path(HF_LEROBOT_HOME) / str(spec.repo_id)
    if (root / "meta" / "info.json").is_file():
        return root
    try:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        return Path(LeRobotDataset(str(spec.repo_id), video_backend="pyav", download_videos=False).root)
    except Exception as err:  # hub, network and schema errors: all "cannot get this dataset"
        raise RerecordInputError(
            f"--input.repo_id {spec.repo_id}: not in {root} and not fetched from the Hub "
            f"({type(err).__name__}: {' '.join(str(err).split())[:200]}); pass --input.root DIR"
        ) from err


class DatasetReader:
    """A LeRobot v3 dataset, episode by episode (UTTG records when there, the ``action`` column otherwise)."""

    def __init__(self, spec: InputSpec) -> None:
        from uttg_collect.replay.dataset import RecordedDataset
        from uttg_collect.replay.errors import ReplayError

        self.spec = spec
        root = dataset_root(spec)
        try:
            self.dataset = RecordedDataset(root)
        except ReplayError as err:
            raise RerecordInputError(" ".join(str(err).split())) from err

    def __len__(self) -> int:
        return self.dataset.num_episodes

    def read(self, index: int) -> InputEpisode:
        from uttg_collect.replay.errors import EpisodeReadError, MissingFieldError
        from uttg_collect.replay.records import load_record

        ds = self.dataset
        label = f"{self.spec.repo_id or ds.repo_id}#{index}"
        origin: dict[str, Any] = {
            "kind": "lerobot",
            "repo_id": self.spec.repo_id,
            "root": str(ds.root),
            "label": label,
            "robot": ds.robot_type,
        }
        try:
            record = load_record(ds.root, index)
        except MissingFieldError:
            record = None
        except EpisodeReadError as err:
            raise SourceEpisodeError(index, str(err)) from err
        try:
            if record is not None and record.has_input:
                rows = recorded_rows(record)
                rate = record.rate("input_hz") or record.rate("input_measured_hz") or _rate(rows.stamps)
                reason = str((record.meta.get("outcome") or {}).get("reason") or "")
                _, poses = record.scene()
                origin.update(input=f"uttg record ({rows.kind})", method=record.method, robot=record.robot)
                return InputEpisode(index, label, rows, rate, "source" in reason, poses or None, origin)
            frames = ds.read_frames(index)
        except (EpisodeReadError, MissingFieldError, ValueError) as err:
            raise SourceEpisodeError(index, " ".join(str(err).split())) from err
        times = np.arange(len(frames.action)) / ds.fps
        origin["input"] = "action column"
        return InputEpisode(index, label, _joint_rows(times, frames.action), ds.fps, True, None, origin)

    def describe(self) -> dict[str, Any]:
        return {"kind": "lerobot", "repo_id": self.spec.repo_id, "root": str(self.dataset.root), "episodes": len(self)}


def open_input(spec: InputSpec) -> NpzReader | DatasetReader:
    """The reader of ``spec``; :class:`RerecordInputError` (one line) when it cannot be opened."""
    if bool(spec.path) == bool(spec.repo_id or spec.root):
        raise RerecordInputError("give exactly one of --input.path FILE.npz or --input.repo_id NAME [--input.root DIR]")
    return NpzReader(spec.path) if spec.path else DatasetReader(spec)


def prepared(episode: InputEpisode, spec: InputSpec, target_robot: str) -> InputEpisode:
    """``episode`` re-sampled (``spec.rate_hz``) and retargeted (``spec.source_robot``) as the spec asks."""
    from dataclasses import replace

    rows, rate = episode.rows, episode.rate_hz
    if spec.rate_hz:
        rows, rate = resample_rows(rows, spec.rate_hz), float(spec.rate_hz)
    if spec.source_robot and rows.kind == "joints":  # asked for: FK -> IK even on the same robot
        from uttg_collect.rerecord.retarget import joints_to_poses

        rows = joints_to_poses(rows, spec.source_robot)
    if len(rows) == 0:
        raise SourceEpisodeError(episode.index, "no input samples")
    return replace(episode, rows=rows, rate_hz=rate)
