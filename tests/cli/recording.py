"""What the ``uttg-record`` CLI tests share: small frames, the dataset loader, a recording ended by a signal."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path

from uttg_collect.cli.record import main

SMALL = ["--sim.width", "64", "--sim.height", "48", "--progress", "false", "--dataset.repo_id", "local/cli_test"]


def load_dataset(root: Path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("local/cli_test", root=root, video_backend="pyav")


def session_args(root: Path) -> list[str]:
    """A long session of 1 s episodes at 10 fps into ``root`` (ended by a signal)."""
    return [
        "--dataset.root",
        str(root),
        "--dataset.num_episodes",
        "50",
        "--dataset.episode_time_s",
        "1",
        "--dataset.fps",
        "10",
        *SMALL,
    ]


def record_until_signalled(root: Path, after_s: float, send: Callable[[], None], episodes: int = 1) -> int:
    """Record 1 s episodes at 10 fps in this process until ``send`` (signals to it) runs: ``after_s`` after
    ``episodes`` episodes were saved (a loaded machine records slower; the signal must come mid-session)."""
    done = threading.Event()

    def signal_later() -> None:
        saved = root / "meta" / "uttg" / "episodes"
        deadline = time.monotonic() + 300.0
        while not done.is_set() and time.monotonic() < deadline:
            if saved.is_dir() and len(list(saved.glob("episode_*.json"))) >= episodes:
                if not done.wait(after_s):
                    send()
                return
            done.wait(0.05)

    thread = threading.Thread(target=signal_later, daemon=True)
    thread.start()
    try:
        return main(session_args(root))
    finally:
        done.set()
