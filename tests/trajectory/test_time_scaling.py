"""Spec §3 (H9) and §4 (H14): time scaling into limits, synchronized quintic PTP; the planner vs its reference."""

import numpy as np
import pytest

from tests.trajectory.plan_reference import reference_build_plan
from tests.trajectory.plan_requests import random_request
from uttg_collect.trajectory.cubic_trajectory import CubicTrajectory
from uttg_collect.trajectory.limits import JointLimits, LimitsError
from uttg_collect.trajectory.plan_builder import build_plan
from uttg_collect.trajectory.ptp import plan_ptp, rest_to_rest_duration
from uttg_collect.trajectory.smoothing_spline import solve_smoothing_spline
from uttg_collect.trajectory.time_scaling import solve_within_limits

RNG = np.random.default_rng(7)


def limits(j=3, v=1.0, a=4.0, jerk=40.0):
    inf = np.full(j, np.inf)
    return JointLimits(-inf, inf, np.full(j, v), np.full(j, a), np.full(j, jerk))


def sampled_peaks(traj, rate=1000.0):
    t = np.arange(0, traj.duration, 1 / rate)
    states = [traj.state(x) for x in t]
    qd = np.abs([s[1] for s in states]).max(axis=0)
    qdd = np.abs([s[2] for s in states]).max(axis=0)
    jerk = np.abs([traj.jerk(x) for x in t]).max(axis=0)
    return qd, qdd, jerk


@pytest.mark.parametrize("mu", [0.5, 0.999])
def test_h9_time_scaled_plans_respect_limits_at_1khz(mu):
    lim = limits()
    for _ in range(10):
        n = 8
        intervals = np.full(n, 1 / 30)
        data = np.cumsum(RNG.normal(scale=0.1, size=(n + 1, 3)), axis=0)
        p = np.ones(n + 1)
        p[0] = 0
        plan = solve_within_limits(intervals, data, p, mu, 1 / 30, np.zeros(3), np.zeros(3), lim)
        assert plan.feasible
        qd, qdd, jerk = sampled_peaks(CubicTrajectory(0.0, plan.solution))
        assert np.all(qd <= lim.velocity * (1 + 1e-6))
        assert np.all(qdd <= lim.acceleration * (1 + 1e-6))
        assert np.all(jerk <= lim.jerk * (1 + 1e-6))


def test_h9_unlimited_leaves_intervals_unchanged():
    intervals = RNG.uniform(0.02, 0.05, 6)
    data = RNG.normal(size=(7, 2))
    p = np.ones(7)
    p[0] = 0
    plan = solve_within_limits(intervals, data, p, 0.9, 0.03, np.zeros(2), np.zeros(2), JointLimits.unlimited(2))
    assert np.allclose(np.diff(plan.solution.times), intervals)


def test_h9_exact_scaling_law():
    """mu = 1, rest to rest: stretching all intervals by alpha scales the peaks by alpha^-1, -2, -3."""
    intervals = np.full(6, 0.2)
    data = np.cumsum(RNG.normal(size=(7, 1)), axis=0)
    p = np.ones(7)
    p[0] = 0
    peaks = []
    for alpha in (1.0, 2.0):
        sol = solve_smoothing_spline(alpha * intervals, data, p, 1.0, 1.0, np.zeros(1), np.zeros(1))
        pk = CubicTrajectory(0.0, sol).peaks()
        peaks.append((pk.velocity.max(), pk.acceleration.max(), pk.jerk.max()))
    ratios = np.array(peaks[0]) / np.array(peaks[1])
    assert np.allclose(ratios, [2.0, 4.0, 8.0], rtol=1e-9)


def test_h14_rest_to_rest_quintic_is_tight_and_synchronized():
    lim = JointLimits(np.full(3, -10), np.full(3, 10), [1.0, 2.0, 0.5], [4.0, 1.0, 8.0], [40.0, 30.0, 100.0])
    q0, qf = np.array([0.0, 0.2, -0.1]), np.array([0.8, -0.3, 0.4])
    ptp = plan_ptp(0.0, q0, qf, lim)
    assert ptp.duration == pytest.approx(rest_to_rest_duration(q0, qf, lim))
    q, qd, qdd = ptp.state(ptp.duration - 1e-12)
    assert np.allclose(q, qf, atol=1e-9) and np.allclose(qd, 0, atol=1e-9) and np.allclose(qdd, 0, atol=1e-6)
    assert ptp.max_ratio(lim) == pytest.approx(1.0, abs=1e-6)
    qd, qdd, _ = sampled_peaks(ptp, rate=10_000)
    assert np.all(qd <= lim.velocity * (1 + 1e-6)) and np.all(qdd <= lim.acceleration * (1 + 1e-6))


def test_h14_general_start_quintic_matches_boundary_states():
    lim = limits(2)
    v0, a0 = np.array([0.5, -0.3]), np.array([1.0, 2.0])
    ptp = plan_ptp(1.0, np.zeros(2), np.array([0.3, 0.1]), lim, v0, a0)
    q, qd, qdd = ptp.state(1.0)
    assert np.allclose(qd, v0, atol=1e-9) and np.allclose(qdd, a0, atol=1e-9)
    q, qd, qdd = ptp.state(ptp.end_time)
    assert np.allclose(q, [0.3, 0.1]) and np.allclose(qd, 0) and np.allclose(qdd, 0)
    assert ptp.max_ratio(lim) <= 1 + 1e-9


def test_limits_validation_messages():
    with pytest.raises(LimitsError, match="lower > upper"):
        JointLimits([1.0], [0.0], [1.0], [1.0], [1.0])
    with pytest.raises(LimitsError, match="> 0"):
        JointLimits([0.0], [1.0], [0.0], [1.0], [1.0])
    with pytest.raises(LimitsError, match="shape"):
        JointLimits([0.0, 0.0], [1.0], [1.0], [1.0], [1.0])
    scaled = limits(1).scaled(0.5, 0.25, 2.0)
    assert scaled.velocity[0] == 0.5 and scaled.acceleration[0] == 1.0 and scaled.jerk[0] == 80.0


# -- the optimized planner equals the straightforward reference (tests/trajectory/plan_reference.py) ----------


def _assert_same_plan(plan, ref):
    traj = plan.trajectory
    assert traj.values.shape == ref.values.shape
    for new, old in (
        (traj.times, ref.times),
        (traj.values, ref.values),
        (traj.accelerations, ref.accelerations),
        (plan.knot_times, ref.knot_times),
    ):
        assert np.abs(new - old).max() <= 1e-10 * max(np.abs(old).max(), 1.0)
    assert plan.feasible == ref.feasible and plan.in_range == ref.in_range


@pytest.mark.parametrize("mu", [0.5, 0.9, 0.999])
@pytest.mark.parametrize("use_jerk", [True, False])
def test_build_plan_equals_reference_planner(mu, use_jerk):
    rng = np.random.default_rng(11 + int(1000 * mu) + use_jerk)
    lim = JointLimits(
        np.full(4, -1.5), np.full(4, 1.5), [1.0, 2.0, 3.0, 8.0], [4.0, 10.0, 20.0, 80.0], [40.0, 200.0, 1000.0, 2000.0]
    )
    for _ in range(40):
        knots = int(rng.choice([1, 2, 3, 5, 12, 50]))
        period = float(rng.choice([0.02, 0.04, 0.1]))
        req = random_request(rng, 4, knots, lim, period)
        inserted = float(rng.choice([1.0, 0.2]))
        plan = build_plan(req, lim, mu, period, inserted, use_jerk)
        _assert_same_plan(plan, reference_build_plan(req, lim, mu, period, inserted, use_jerk))


def test_build_plan_equals_reference_planner_unlimited_and_partly_unlimited():
    rng = np.random.default_rng(5)
    inf = np.full(3, np.inf)
    partly = JointLimits(-inf, inf, [1.0, np.inf, 2.0], [np.inf, 5.0, 10.0], [np.inf, np.inf, 100.0])
    for lim in (JointLimits.unlimited(3), partly):
        for _ in range(10):
            req = random_request(rng, 3, 8, limits(), 0.04)
            _assert_same_plan(build_plan(req, lim, 0.9, 0.04), reference_build_plan(req, lim, 0.9, 0.04))


def test_reused_work_arrays_do_not_leak_between_plans():
    """Plans of the same shape share work arrays: alternating limits, jerk limiting and shapes must not matter."""
    rng = np.random.default_rng(3)
    slow = JointLimits(np.full(3, -1.5), np.full(3, 1.5), [0.5, 1.0, 2.0], [2.0, 5.0, 10.0], [20.0, 50.0, 100.0])
    fast = slow.scaled(3.0, 3.0, 3.0)
    for i in range(30):
        lim, use_jerk = (slow, fast)[i % 2], bool(i % 3)
        req = random_request(rng, 3, int(rng.choice([6, 6, 9])), slow, 0.04)
        _assert_same_plan(
            build_plan(req, lim, 0.95, 0.04, 1.0, use_jerk), reference_build_plan(req, lim, 0.95, 0.04, 1.0, use_jerk)
        )
