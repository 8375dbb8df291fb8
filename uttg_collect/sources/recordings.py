"""Recorded operator streams for the replay source: ``.npz`` files and LeRobot datasets' ``action`` column.

- ``.npz`` (the ``uttg-evaluate stream`` format): ``action`` (N, A), ``timestamp`` (N,) [, ``episode_index``];
  when the file also has ``episodes`` and ``initial_<object>_pose`` rows (the shared ALOHA recordings), each
  episode carries its initial scene.
- LeRobot dataset (``repo_id`` + ``root``): the ``action`` column per episode at the dataset's fps; when the
  dataset was recorded by ``uttg-record``, each episode's stored initial scene comes along.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uttg_collect.sources.base import SourceStartError


@dataclass(frozen=True)
class RecordedEpisode:
    label: str
    times: np.ndarray  # (N,) from 0 [s]
    values: np.ndarray  # (N, A)
    scene: dict[str, np.ndarray] | None = None  # reset keyword (e.g. "cube_pose") -> pose

    @property
    def native_rate(self) -> float:
        return float(1.0 / np.median(np.diff(self.times)))


def load_npz(path: str | Path) -> list[RecordedEpisode]:
    from uttg_collect.evaluation.recording import RecordingError, load_joint_stream

    path = Path(path)
    try:
        episodes = load_joint_stream(path)
    except RecordingError as err:
        raise SourceStartError(f"replay: {err}") from err
    scenes: dict[int, dict[str, np.ndarray]] = {}
    with np.load(path) as npz:
        if "episodes" in npz.files:
            ids = [int(e) for e in npz["episodes"]]
            keys = [k for k in npz.files if k.startswith("initial_") and k.endswith("_pose")]
            for row, ep in enumerate(ids):
                scenes[ep] = {k[len("initial_") :]: np.asarray(npz[k][row], dtype=float) for k in keys}
    return [
        RecordedEpisode(f"{path.name}#{ep.index}", ep.times, ep.values, scenes.get(ep.index) or None) for ep in episodes
    ]


def load_lerobot(repo_id: str, root: str | Path | None) -> list[RecordedEpisode]:
    """Episodes of a LeRobot dataset's ``action`` column (local ``root`` or the Hub cache)."""
    try:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        dataset = LeRobotDataset(repo_id, root=root, video_backend="pyav", download_videos=False)
        table = dataset.hf_dataset.select_columns(["action", "episode_index", "frame_index"]).with_format("numpy")
        actions = np.asarray(table["action"], dtype=float)
        episode_index = np.asarray(table["episode_index"], dtype=int)
        frame_index = np.asarray(table["frame_index"], dtype=int)
    except Exception as err:  # hub, parquet and schema errors all mean "cannot replay this"
        where = root or f"the Hub cache (HF_LEROBOT_HOME)/{repo_id}"
        raise SourceStartError(
            f"replay: cannot read the action column of dataset {repo_id!r} at {where}: {type(err).__name__}: {err}"
        ) from err
    fps = float(dataset.fps)
    scenes = _uttg_scenes(Path(dataset.root))
    out = []
    for ep in sorted(set(episode_index.tolist())):
        mask = episode_index == ep
        order = np.argsort(frame_index[mask])
        values = actions[mask][order]
        out.append(RecordedEpisode(f"{repo_id}#{ep}", np.arange(len(values)) / fps, values, scenes.get(ep)))
    return out


def _uttg_scenes(root: Path) -> dict[int, dict[str, np.ndarray]]:
    from uttg_collect.dataset.episode_store import list_episode_records, load_episode_record

    scenes = {}
    for index in list_episode_records(root):
        try:
            scene = load_episode_record(root, index).meta.get("scene", {})
        except (OSError, ValueError):
            continue
        poses = {k: np.asarray(v, dtype=float) for k, v in scene.items() if k.endswith("_pose")}
        if poses:
            scenes[index] = poses
    return scenes
