"""What the ``uttg-record`` CLI tests share: small frames, the dataset loader, a recording ended by a signal."""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path

from uttg_collect.cli.record import main

SMALL = ["--sim.width", "64", "--sim.height", "48", "--progress", "false", "--dataset.repo_id", "local/cli_test"]


def load_dataset(root: Path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("local/cli_test", root=root, video_backend="pyav")


def record_until_signalled(root: Path, after_s: float, send: Callable[[], None]) -> int:
    """Record 1 s episodes at 10 fps in this process until ``send`` (signals to it) runs ``after_s`` in."""
    timer = threading.Timer(after_s, send)
    timer.start()
    try:
        return main(["--dataset.root", str(root), "--dataset.num_episodes", "50", "--dataset.episode_time_s", "1",
                     "--dataset.fps", "10", *SMALL])
    finally:
        timer.cancel()
