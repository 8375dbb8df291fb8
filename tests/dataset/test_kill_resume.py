"""SIGKILL in the middle of a recording: every committed episode loads, and --resume true continues."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from tests.dataset.conftest import load
from uttg_collect.dataset.episode_store import read_commit
from uttg_collect.dataset.recovery import repair

ARGS = [
    "--dataset.episode_time_s",
    "1.5",
    "--dataset.fps",
    "10",
    "--sim.width",
    "64",
    "--sim.height",
    "48",
    "--progress",
    "false",
    "--dataset.repo_id",
    "local/test_ds",
]


@pytest.mark.parametrize("clock", ["sim", "wall"])  # wall: the dataset is written by the recorder process
def test_sigkill_mid_recording_then_load_and_resume(tmp_path, clock: str) -> None:
    root = tmp_path / "ds"
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    cmd = [
        sys.executable,
        "-m",
        "uttg_collect.cli.record",
        "--dataset.root",
        str(root),
        "--dataset.num_episodes",
        "50",
        "--clock",
        clock,
        *ARGS,
    ]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and proc.poll() is None:
            commit = read_commit(root) if root.exists() else None
            if commit and commit["episodes"] >= 2:
                break
            time.sleep(0.05)
        time.sleep(0.4)  # into the next episode
        assert proc.poll() is None, "the recorder exited before it could be killed"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    committed = read_commit(root)["episodes"]
    assert committed >= 2
    try:  # usually loads as is; a kill during a save needs the repair that --resume runs
        ds = load(root)
    except Exception:  # noqa: BLE001
        repair(root)
        ds = load(root)
    assert ds.num_episodes == committed and len(ds) == 15 * committed

    from uttg_collect.cli.record import main

    code = main(
        ["--resume", "true", "--dataset.root", str(root), "--dataset.num_episodes", "1", "--clock", clock, *ARGS]
    )
    assert code == 0
    ds = load(root)
    assert ds.num_episodes == committed + 1
    assert ds[len(ds) - 1]["episode_index"] == committed
