"""``uttg-record`` end of run: two SIGINTs 10 ms apart are one request; episodes without input are not saved."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from tests.cli.recording import SMALL, record_until_signalled, session_args
from tests.cli.recording import load_dataset as _load
from uttg_collect.cli.record import main

BIN = Path(sys.executable).parent


def test_two_sigints_10ms_apart_end_with_the_summary(tmp_path) -> None:
    root = tmp_path / "sigint"
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    proc = subprocess.Popen(
        [str(BIN / "uttg-record"), *session_args(root)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=tmp_path,
    )
    lines: list[str] = []
    saved = threading.Event()

    def read_stderr() -> None:
        for line in proc.stderr:
            lines.append(line)
            if "episode 0 saved" in line:
                saved.set()

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    try:
        assert saved.wait(timeout=240), "".join(lines)
        proc.send_signal(signal.SIGINT)
        time.sleep(0.01)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    reader.join(timeout=5)
    err = "".join(lines)
    assert proc.returncode == 130, err[-3000:]
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert "Dataset:" in out and "stopped: interrupted" in out, out
    assert "load it with LeRobotDataset" in out  # at least episode 0 is in it, and it loads
    assert _load(root).num_episodes >= 1


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_episodes_without_input_are_not_saved_by_default(tmp_path, capsys) -> None:
    root = tmp_path / "empty"
    args = [
        "--source.type",
        "pose_stream",
        "--source.port",
        str(_free_udp_port()),
        "--dataset.num_episodes",
        "1",
        "--dataset.episode_time_s",
        "0.6",
        "--dataset.fps",
        "10",
        "--sim.cameras",
        "[]",
        *SMALL,
    ]
    code = main(["--dataset.root", str(root), *args])
    out = capsys.readouterr().out
    assert code == 0
    assert "0 episode(s) saved (0 in the dataset)" in out and "3 received no input (not saved)" in out, out
    assert "stopped: 3 episodes in a row received no input" in out
    assert "load it with LeRobotDataset" not in out

    kept = tmp_path / "kept"
    code = main(["--dataset.root", str(kept), "--dataset.save_empty", "true", *args])
    out = capsys.readouterr().out
    assert code == 0
    assert "1 episode(s) saved (1 in the dataset)" in out and "load it with LeRobotDataset" in out, out
    ds = _load(kept)
    assert ds.num_episodes == 1 and len(ds) == 6


def test_the_first_sigterm_is_one_request(tmp_path) -> None:
    """A SIGTERM, then SIGINT 10 ms later (same request), in-process: exit 130, the dataset loads."""
    root = tmp_path / "term"

    def send() -> None:
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.01)
        os.kill(os.getpid(), signal.SIGINT)

    code = record_until_signalled(root, 1.5, send)
    assert code == 130
    ds = _load(root)  # finalized: it loads, and every saved episode is complete
    assert len(ds) == 10 * ds.num_episodes
