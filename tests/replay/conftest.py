"""One small dataset recorded by ``uttg-record`` for all replay/evaluation tests (built once per session).

Episodes 0 and 1: the scripted operator (pose input, IK, ``uttg-smooth``), 2 s each. Episode 2, appended with
``--resume true``: episode 0's actions replayed as joint input at 5 Hz through ``zoh`` - deliberately jerky.
64x48 camera, H.264. Tests that damage files work on a copy (``dataset_copy``).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import uttg_collect.envs  # noqa: F401  (headless GL backend before MuJoCo loads)

os.environ.setdefault("HF_HUB_OFFLINE", "1")

COMMON = [
    "--dataset.episode_time_s",
    "2",
    "--sim.width",
    "64",
    "--sim.height",
    "48",
    "--dataset.vcodec",
    "h264",
    "--progress",
    "false",
    "--log_level",
    "WARNING",
    "--dataset.repo_id",
    "local/replay_test",
]
JERKY = 2


def _record(argv: list[str]) -> None:
    from uttg_collect.cli.record import main

    assert main(argv) == 0, f"uttg-record {' '.join(argv)} failed"


def _joint_demo(root: Path, path: Path) -> None:
    """Episode 0's recorded actions as a joint stream (.npz: action, timestamp) for the replay source."""
    from uttg_collect.replay.dataset import RecordedDataset

    frames = RecordedDataset(root).read_frames(0)
    np.savez(path, action=frames.action, timestamp=frames.timestamp)


@pytest.fixture(scope="session")
def recorded_dataset(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("replay_ds")
    root = base / "ds"
    _record(["--dataset.root", str(root), "--dataset.num_episodes", "2", *COMMON])
    demo = base / "demo.npz"
    _joint_demo(root, demo)
    _record(
        [
            "--dataset.root",
            str(root),
            "--resume",
            "true",
            "--dataset.num_episodes",
            "1",
            "--source.type",
            "replay",
            "--source.path",
            str(demo),
            "--source.rate_hz",
            "5",
            "--generator.method",
            "zoh",
            *COMMON,
        ]
    )
    return root


@pytest.fixture
def dataset_copy(recorded_dataset: Path, tmp_path: Path) -> Path:
    root = tmp_path / "ds"
    shutil.copytree(recorded_dataset, root)
    return root
