"""Small inputs for the re-record tests, made here (no shared data): a joint stream and a plain LeRobot dataset.

The stream: 4 ALOHA episodes of 0.6 s at 50 Hz, the home pose with the right arm's waist moving a little.
The plain dataset: the same 4 episodes written as LeRobot frames (``observation.state``, ``action``) with no
``meta/uttg/`` records, one data file per episode, so one file can be damaged on its own.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("HF_HUB_OFFLINE", "1")

FPS = 50
EPISODES = 4
FRAMES = 30


def joint_episodes() -> list[np.ndarray]:
    from uttg_collect.kinematics import load_robot

    robot = load_robot("aloha")
    home = np.asarray(robot.home_action, dtype=float)
    t = np.arange(FRAMES) / FPS
    out = []
    for ep in range(EPISODES):
        q = np.tile(home, (FRAMES, 1))
        q[:, 7] += 0.05 * (ep + 1) * np.sin(2 * np.pi * t)  # right waist
        out.append(q)
    return out


@pytest.fixture(scope="session")
def joint_npz(tmp_path_factory) -> Path:
    episodes = joint_episodes()
    path = tmp_path_factory.mktemp("rerecord_npz") / "stream.npz"
    np.savez(
        path,
        action=np.concatenate(episodes).astype(np.float32),
        timestamp=np.concatenate([np.arange(FRAMES) / FPS] * EPISODES).astype(np.float32),
        episode_index=np.repeat(np.arange(EPISODES), FRAMES).astype(np.int32),
    )
    return path


@dataclass
class _Frame:
    index: int
    state: np.ndarray
    action: np.ndarray
    images: dict


@pytest.fixture(scope="session")
def plain_dataset(tmp_path_factory) -> Path:
    """A LeRobot dataset without UTTG records (written by the project's writer, then ``meta/uttg`` removed)."""
    from uttg_collect.dataset.writer import DatasetRecorder, DatasetSpec
    from uttg_collect.kinematics import load_robot

    root = tmp_path_factory.mktemp("rerecord_plain") / "plain"
    robot = load_robot("aloha")
    spec = DatasetSpec("local/plain", root, FPS, "aloha", tuple(robot.action_names), (), 48, 64, "move", video=False)
    recorder = DatasetRecorder(spec)
    for q in joint_episodes():
        for i, row in enumerate(q):
            recorder.add_frame(_Frame(i, row.astype(np.float32), row.astype(np.float32), {}))
        recorder.save_episode({"task": "move"}, {})
    recorder.close()
    shutil.rmtree(root / "meta" / "uttg")
    return root


@pytest.fixture
def damaged_dataset(plain_dataset: Path, tmp_path: Path) -> Path:
    """The plain dataset with episode 1's data file overwritten by garbage."""
    from uttg_collect.replay.dataset import RecordedDataset

    root = tmp_path / "damaged"
    shutil.copytree(plain_dataset, root)
    (root / RecordedDataset(root).data_file(1)).write_bytes(b"not a parquet file")
    return root
