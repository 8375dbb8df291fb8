"""``scripts/study_scheduled_bound.py``'s causal schedule speed: the speed at a tick uses no later input sample."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))

from study_scheduled_bound import BankProblem, SpeedSource

from uttg_collect.evaluation.recording import Episode

RATE_IN, RATE_OUT, NATIVE = 25.0, 200.0, 50.0


def episode(seed: int, change_after: float | None = None) -> Episode:
    """4 s of a random walk at the native rate; with ``change_after``, the samples after that time redrawn."""
    times = np.arange(200) / NATIVE
    values = np.cumsum(np.random.default_rng(seed).normal(0.0, 0.01, (len(times), 3)), axis=0)
    if change_after is not None:
        later = times > change_after + 1e-6
        values[later] += np.random.default_rng(seed + 1).normal(0.0, 0.05, (int(later.sum()), 3))
    return Episode(0, times, values)


def speeds(ep: Episode, source: SpeedSource) -> np.ndarray:
    return BankProblem([ep], np.arange(3), RATE_IN, RATE_OUT, 12).speed_of(source)[0]


@pytest.mark.parametrize(
    "source",
    [
        SpeedSource("ema", tau_ms=80.0),
        SpeedSource("ar", tau_ms=40.0, release_ms=320.0),
        SpeedSource("euro", min_cutoff=1.0, beta=64.0),
    ],
)
def test_causal_speed_ignores_later_samples(source: SpeedSource) -> None:
    ratio = int(RATE_OUT / RATE_IN)
    k = 50  # input sample k is stamped k / RATE_IN; ticks k*R .. k*R + R-1 have it as their newest sample
    before, after = speeds(episode(0), source), speeds(episode(0, change_after=k / RATE_IN), source)
    last = (k + 1) * ratio  # the first tick that has sample k + 1
    np.testing.assert_array_equal(before[:last], after[:last])
    assert not np.allclose(before[last:], after[last:])  # the change does reach the later ticks


def test_oracle_speed_looks_ahead() -> None:
    """The check above is not vacuous: the oracle's centred speed at a tick moves with later samples."""
    k, ratio = 50, int(RATE_OUT / RATE_IN)
    source = SpeedSource(sigma_ms=400.0)
    before, after = speeds(episode(0), source), speeds(episode(0, change_after=k / RATE_IN), source)
    assert not np.allclose(before[: k * ratio], after[: k * ratio])
