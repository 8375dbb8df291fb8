"""Actuator groups share one input stage (One Euro, predictor) over the whole vector: the output is that of
one generator per group fed its own columns, and the shared filters run once per sample."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.trajectory.streams import bounded_limits, drive
from uttg_collect.methods import make_follower
from uttg_collect.trajectory.grouped import GroupedFollower

GROUPS = [[0, 1, 2], [3], [4, 5]]
METHODS = ["uttg-smooth", "uttg-fast", "uttg-rapid+kf", "uttg-precise+kf", "uttg-rapid"]


def operator(seed: int, rate_in: float = 25.0, t_end: float = 3.0) -> list[tuple[float, np.ndarray]]:
    """A noisy multi-joint motion with a jump and a pause: every filter path (smoothing, lead, gap reset)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, t_end, 1.0 / rate_in)
    t = t[(t < 1.2) | (t > 1.6)]  # a 0.4 s pause: the predictor resets
    q = 0.4 * np.sin(2 * np.pi * rng.uniform(0.2, 1.0, 6) * t[:, None] + rng.uniform(0, 6, 6))
    q += rng.normal(scale=0.003, size=q.shape)
    q[t > 2.2, 3] += 1.0  # a jump on the single-joint group
    return [(float(a), b) for a, b in zip(t, q)]


@pytest.mark.parametrize("method", METHODS)
@given(seed=st.integers(0, 10_000))
@settings(max_examples=10, deadline=None)
def test_groups_sharing_one_stage_equal_one_generator_per_group(method: str, seed: int) -> None:
    limits = bounded_limits(6)
    events = operator(seed)
    grouped = make_follower(method, limits, 25.0, 200.0, GROUPS)
    assert isinstance(grouped, GroupedFollower) and grouped.input is not None
    grouped.reset(0.0, events[0][1])
    _, shared = drive(grouped, events, 3.5, rate=200.0)
    for group in GROUPS:
        alone = make_follower(method, limits.subset(np.array(group)), 25.0, 200.0)
        alone.reset(0.0, events[0][1][group])
        _, own = drive(alone, [(t, q[group]) for t, q in events], 3.5, rate=200.0)
        np.testing.assert_array_equal(shared[:, :, group], own)


def test_the_shared_filters_run_once_per_sample() -> None:
    grouped = make_follower("uttg-fast", bounded_limits(6), 25.0, 200.0, GROUPS)
    assert isinstance(grouped, GroupedFollower) and grouped.input is not None
    predictors = {id(m.predictor) for m in grouped.members}  # type: ignore[attr-defined]
    assert predictors == {id(grouped.input.predictor)}
    events = operator(0)
    grouped.reset(0.0, events[0][1])
    drive(grouped, events, 3.5, rate=200.0)
    kalman = grouped.input.predictor
    assert kalman is not None and kalman.resets == 1  # the pause, counted once for all groups


def test_baselines_keep_their_own_groups() -> None:
    grouped = make_follower("linear", bounded_limits(6), 25.0, 200.0, GROUPS)
    assert isinstance(grouped, GroupedFollower) and grouped.input is None
