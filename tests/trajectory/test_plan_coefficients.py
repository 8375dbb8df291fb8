"""The running plan as coefficients (what the live servo evaluates when the planner falls behind) equals the
plan itself: same positions, velocities and accelerations at every time until the next re-plan, for every
plan type (spline, quintic start-up move, chained stop-then-move, grouped actuators), through ``to_flat``."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.trajectory.streams import bounded_limits
from uttg_collect.methods import make_follower
from uttg_collect.trajectory.piecewise import end_time, evaluate_state, flat_size, from_flat, to_flat


def _members(follower):
    return getattr(follower, "members", [follower])


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    method=st.sampled_from(["uttg-smooth", "uttg-fast", "uttg-precise", "uttg-rapid+kf"]),
    grouped=st.booleans(),
    jump=st.booleans(),
)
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


def _driven(method: str, seed: int, until: float):
    rng = np.random.default_rng(seed)
    follower = make_follower(method, bounded_limits(3), 25.0, 200.0, groups=[[0, 1], [2]])
    follower.reset(0.0, np.zeros(3))
    q = np.zeros(3)
    for k in range(int(until * 200)):
        t = k * 0.005
        if k % 8 == 0:
            q = np.clip(q + rng.normal(0.0, 0.08, 3), -1.4, 1.4)
            follower.push(t, q)
        follower.state(t)
    return follower, rng


@pytest.mark.parametrize("method", ["uttg-smooth", "uttg-fast", "uttg-precise"])
def test_restore_undoes_a_replan_exactly(method: str) -> None:
    """What the planner process does when a re-plan came too late: put the follower back, re-plan later."""
    follower, _ = _driven(method, 1, 1.0)
    twin, _ = _driven(method, 1, 1.0)
    for f in (follower, twin):
        f.push(1.0, np.array([0.5, -0.5, 0.2]))
    saved = follower.checkpoint()
    follower.state(1.0)  # re-plans (the new input), which must be undone
    follower.state(1.2)
    follower.restore(saved)
    for t in np.arange(1.0, 2.0, 0.005):
        np.testing.assert_array_equal(follower.state(t)[0], twin.state(t)[0])


@pytest.mark.parametrize("method", ["uttg-smooth", "uttg-fast", "uttg-precise"])
def test_after_skip_to_the_follower_continues_what_was_evaluated_meanwhile(method: str) -> None:
    """The servo evaluated the published plan for the ticks the planner missed; after ``skip_to`` the follower
    re-plans from that plan's state, so the command stays continuous (C2) across the gap."""
    follower, _ = _driven(method, 2, 1.0)
    plan = follower.plan()
    gap = np.arange(1.0, 1.15, 0.005)  # 30 ticks the servo sent from the plan
    sent = [evaluate_state(plan, t, 3) for t in gap]
    follower.skip_to(1.15)
    follower.push(1.12, np.array([0.3, 0.1, -0.2]))  # input queued during the stall
    after = [follower.state(t) for t in np.arange(1.15, 1.3, 0.005)]
    q, qd, qdd = sent[-1]
    nq, nqd, nqdd = after[0]
    limits = bounded_limits(3)
    # one tick apart: position moves at most v*dt, velocity at most a*dt, acceleration at most j*dt
    assert np.all(np.abs(nq - q) <= limits.velocity * 0.005 + 1e-9)
    assert np.all(np.abs(nqd - qd) <= limits.acceleration * 0.005 + 1e-9)
    assert np.all(np.abs(nqdd - qdd) <= limits.jerk * 0.005 + 1e-9)
