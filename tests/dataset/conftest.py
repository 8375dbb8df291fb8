"""Tiny recordings written straight through the dataset recorder (no sim): 14-D state/action, a 64x48 camera."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("HF_HUB_OFFLINE", "1")

NAMES = tuple(f"j{i}" for i in range(14))


def make_spec(root, cameras=("top",), fps: int = 20, **kwargs):
    from uttg_collect.dataset.writer import DatasetSpec

    return DatasetSpec(
        repo_id="local/test_ds",
        root=root,
        fps=fps,
        robot_type="aloha",
        action_names=NAMES,
        cameras=tuple(cameras),
        height=48,
        width=64,
        task="test task",
        **kwargs,
    )


def add_episode(recorder, frames: int = 12, value: float = 0.0, save: bool = True) -> int | None:
    from uttg_collect.pipeline.frames import Frame

    for n in range(frames):
        image = np.full((48, 64, 3), (10 * n) % 255, np.uint8)
        images = {camera: image for camera in recorder.spec.cameras}
        recorder.add_frame(Frame(n, n / recorder.spec.fps, np.full(14, value), np.full(14, value + n), images))
    if not save:
        return None
    meta = {"scene": {"seed": int(value), "cube_pose": [0.1, 0.5, 0.05, 1, 0, 0, 0]}, "outcome": {"success": True}}
    return recorder.save_episode(meta, {"frame_t": np.arange(frames) / recorder.spec.fps})


def load(root, **kwargs):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("local/test_ds", root=root, video_backend="pyav", **kwargs)


@pytest.fixture
def spec_factory(tmp_path):
    return lambda **kwargs: make_spec(tmp_path / "ds", **kwargs)
