"""The running plan as coefficients (what the live servo evaluates when the planner falls behind) equals the
plan itself: same positions, velocities and accelerations at every time until the next re-plan, for every
plan type (spline, quintic start-up move, chained stop-then-move, grouped actuators), through ``to_flat``."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.trajectory.streams import bounded_limits
from uttg_collect.methods import make_follower
from uttg_collect.trajectory.piecewise import end_time, evaluate_state, flat_size, from_flat, to_flat


def _members(follower):
    return getattr(follower, "members", [follower])


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), method=st.sampled_from(["uttg-smooth", "uttg-fast", "uttg-precise",
                                                             "uttg-rapid+kf"]),
       grouped=st.booleans(), jump=st.booleans())
def test_published_plan_continues_the_running_plan_exactly(seed: int, method: str, grouped: bool, jump: bool) -> None:
    rng = np.random.default_rng(seed)
    limits = bounded_limits(4)
    groups = [[0, 1], [2], [3]] if grouped else None
    follower = make_follower(method, limits, 25.0, 200.0, groups=groups)
    follower.reset(0.0, np.zeros(4))
    t_stop = rng.uniform(0.1, 1.5)
    q = np.zeros(4)
    for t in np.arange(0.0, t_stop, 0.005):
        if abs(t * 25.0 - round(t * 25.0)) < 1e-9:
            q = np.clip(q + rng.normal(0.0, 0.05, 4), -1.4, 1.4)
            if jump and rng.random() < 0.1:
                q = rng.uniform(-1.4, 1.4, 4)  # far: the quintic (or chained) move
            follower.push(t, q)
        follower.state(t)
    plan = follower.plan()
    assert plan is not None
    flat = np.empty(flat_size(plan))
    assert to_flat(plan, flat) == len(flat)
    copied = from_flat(flat)
    later = np.sort(rng.uniform(t_stop, end_time(plan) + 0.5, 50))
    columns = groups or [list(range(4))]
    for t in later:
        expected = np.empty((3, 4))
        for cols, member in zip(columns, _members(follower)):
            expected[:, cols] = member._plan.state(t)
        got = np.array(evaluate_state(copied, t, 4))
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)
    rest = np.array(evaluate_state(copied, end_time(plan) + 1.0, 4))
    assert np.all(rest[1:] == 0.0)  # a plan ends at rest


def test_a_reset_follower_publishes_its_rest() -> None:
    follower = make_follower("uttg-smooth", bounded_limits(3), 25.0, 200.0)
    follower.reset(0.0, np.array([0.1, -0.2, 0.3]))
    q, qd, qdd = evaluate_state(follower.plan(), 5.0, 3)
    np.testing.assert_array_equal(q, [0.1, -0.2, 0.3])
    assert not qd.any() and not qdd.any()


def test_baselines_have_no_plan() -> None:
    follower = make_follower("linear", bounded_limits(3), 25.0, 200.0)
    follower.reset(0.0, np.zeros(3))
    assert follower.plan() is None
