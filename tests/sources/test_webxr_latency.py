"""``scripts/bench_webxr_latency.py``'s analysis on an episode log whose answer is known."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))

from bench_webxr_latency import analyse, step_script


def _log(tmp_path: Path, steps: list[float], transport: float, reaction: float) -> Path:
    """Bursts of 72 Hz inputs at ``steps``; the arm still until ``reaction`` after each burst's arrival."""
    dt = 0.005
    t = np.arange(0.0, 6.0, dt)
    q = np.zeros((len(t), 14))
    stamps = np.concatenate([s + np.arange(14) / 72.0 for s in steps])
    for k, s in enumerate(steps):
        first = int(np.ceil((s + transport + reaction) / dt - 1e-9))
        q[first:, :6] += (k + 1) * 0.01 * np.minimum(1.0, (t[first:, None] - t[first] + dt) / 0.3)
    path = tmp_path / "episode_000000.npz"
    np.savez(
        path,
        input_stamp=stamps,
        input_arrival=stamps + transport,
        command_t=t,
        command_late_s=np.full(len(t), 0.0005, dtype=np.float32),
        command_q=q,
    )
    return path


def test_the_first_moved_command_after_each_step_is_found(tmp_path: Path) -> None:
    result = analyse(_log(tmp_path, [1.0, 2.2, 3.4, 4.6], transport=0.002, reaction=0.026), gap_s=0.5)
    assert result["steps"] == 3 and result["measured"] == 3  # the first burst has no gap before it
    # the command tick is the first on the 5 ms grid at or after arrival + reaction, sent 0.5 ms late
    for key in ("p50", "max"):
        assert 28.0 <= result["page_to_command_ms"][key] <= 33.0 + 0.5
        assert result["page_to_arrival_ms"][key] == pytest.approx(2.0, abs=1e-6)


def test_the_step_script_alternates_two_heights_in_bursts() -> None:
    js = step_script(1200, 200)
    assert "phase > 200" in js and "0.03 * (cycle % 2)" in js and 'handedness: "left"' in js
