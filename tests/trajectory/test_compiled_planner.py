"""The compiled planner equals the numpy planner it replaced (``tests/trajectory/numpy_planner``) to 1e-9.

Fixtures of the existing equality tests plus hypothesis sweeps over plan shapes, weights, start states and
(partly unlimited) limits; the PTP quintic and the root finder against numpy's companion-matrix roots.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.trajectory.numpy_planner.plan_builder import build_plan as numpy_build_plan
from tests.trajectory.numpy_planner.ptp import plan_ptp as numpy_plan_ptp
from tests.trajectory.numpy_planner.smoothing_spline import solve_smoothing_spline as numpy_spline
from tests.trajectory.plan_requests import random_request
from uttg_collect.trajectory.compiled.roots import real_roots
from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.plan_builder import PlanRequest, build_plan
from uttg_collect.trajectory.ptp import plan_ptp
from uttg_collect.trajectory.smoothing_spline import SplineError, solve_smoothing_spline

REL = 1e-9


def _close(new: np.ndarray, old: np.ndarray) -> None:
    assert new.shape == old.shape
    assert np.abs(new - old).max(initial=0.0) <= REL * max(np.abs(old).max(initial=0.0), 1.0)


def _assert_same_plan(request: PlanRequest, lim: JointLimits, mu: float, t_ref: float, **kw: float | bool) -> None:
    new, old = build_plan(request, lim, mu, t_ref, **kw), numpy_build_plan(request, lim, mu, t_ref, **kw)
    a, b = new.trajectory, old.trajectory
    for x, y in (
        (a.times, b.times),
        (a.values, b.values),
        (a.accelerations, b.accelerations),
        (a.knot_velocities, b.knot_velocities),
        (new.knot_times, old.knot_times),
    ):
        _close(x, y)
    assert (new.feasible, new.in_range) == (old.feasible, old.in_range)
    assert new.in_range == a.stays_within(*lim.allowed_range(request.q))


ALOHA_LIKE = JointLimits(
    np.full(4, -1.5), np.full(4, 1.5), [1.0, 2.0, 3.0, 8.0], [4.0, 10.0, 20.0, 80.0], [40.0, 200.0, 1000.0, 2000.0]
)


@pytest.mark.parametrize("mu", [0.5, 0.9, 0.999])
@pytest.mark.parametrize("use_jerk", [True, False])
def test_compiled_plans_equal_the_numpy_planner(mu: float, use_jerk: bool) -> None:
    rng = np.random.default_rng(17 + int(1000 * mu) + use_jerk)
    for _ in range(40):
        knots = int(rng.choice([1, 2, 3, 5, 12, 50]))
        period = float(rng.choice([0.02, 0.04, 0.1]))
        request = random_request(rng, 4, knots, ALOHA_LIKE, period)
        inserted = float(rng.choice([1.0, 0.2]))
        _assert_same_plan(request, ALOHA_LIKE, mu, period, inserted_weight=inserted, use_jerk=use_jerk)


limit_values = st.sampled_from([0.5, 1.0, 3.0, 20.0, np.inf])


@st.composite
def limits_and_requests(draw: st.DrawFn) -> tuple[JointLimits, PlanRequest, float, float, float, bool]:
    joints = draw(st.integers(1, 14))
    vel = np.array(draw(st.lists(limit_values, min_size=joints, max_size=joints)))
    acc = 4.0 * np.array(draw(st.lists(limit_values, min_size=joints, max_size=joints)))
    jerk = 40.0 * np.array(draw(st.lists(limit_values, min_size=joints, max_size=joints)))
    bound = draw(st.sampled_from([0.3, 1.5, np.inf]))
    lim = JointLimits(np.full(joints, -bound), np.full(joints, bound), vel, acc, jerk)
    rng = np.random.default_rng(draw(st.integers(0, 2**31)))
    period = draw(st.sampled_from([1 / 90, 0.02, 0.04, 0.1]))
    knots = draw(st.sampled_from([1, 2, 3, 4, 7, 20, 50]))
    finite_lim = JointLimits(lim.lower, lim.upper, np.minimum(vel, 5.0), np.minimum(acc, 40.0), jerk)
    request = random_request(rng, joints, knots, finite_lim, period)
    mu = draw(st.sampled_from([0.3, 0.5, 0.8, 0.95, 0.999, 1.0]))
    return lim, request, mu, period, draw(st.sampled_from([1.0, 0.2, 5.0])), draw(st.booleans())


@settings(max_examples=150, deadline=None, derandomize=True)
@given(case=limits_and_requests())
def test_compiled_plans_equal_the_numpy_planner_on_random_plans(
    case: tuple[JointLimits, PlanRequest, float, float, float, bool],
) -> None:
    lim, request, mu, period, inserted, use_jerk = case
    _assert_same_plan(request, lim, mu, period, inserted_weight=inserted, use_jerk=use_jerk)


finite = st.floats(-2.0, 2.0, allow_nan=False)


@settings(max_examples=100, deadline=None, derandomize=True)
@given(
    n=st.integers(2, 14),
    joints=st.integers(1, 4),
    seed=st.integers(0, 2**31),
    mu=st.floats(0.3, 1.0),
    constrain=st.booleans(),
)
def test_compiled_spline_equals_the_numpy_spline(n: int, joints: int, seed: int, mu: float, constrain: bool) -> None:
    rng = np.random.default_rng(seed)
    t_ref = float(rng.choice([1 / 50, 1 / 30, 0.1, 1.0]))
    intervals = rng.uniform(0.3, 3.0, n) * t_ref
    data = rng.uniform(-2, 2, (n + 1, joints))
    p = rng.choice([0.3, 1.0, 3.0, 10.0], n + 1)
    p[0] = 0.0 if rng.random() < 0.7 else p[0]
    v0, a0, v_end, a_end = rng.uniform(-2, 2, (4, joints)) / np.array([[1], [t_ref], [1], [t_ref]])
    args = (intervals, data, p, mu, t_ref, v0, a0, v_end, a_end, constrain)
    new, old = solve_smoothing_spline(*args), numpy_spline(*args)
    _close(new.times, old.times)
    _close(new.values, old.values)
    _close(new.accelerations * t_ref**2, old.accelerations * t_ref**2)


def test_spline_errors_name_the_problem() -> None:
    intervals, data, p = np.array([0.1, 0.0, 0.1]), np.zeros((4, 2)), np.ones(4)
    with pytest.raises(SplineError, match="piece durations must be > 0"):
        solve_smoothing_spline(intervals, data, p, 0.9, 0.1, np.zeros(2), np.zeros(2))
    with pytest.raises(SplineError, match=">= 0"):
        solve_smoothing_spline(np.full(3, 0.1), data, -p, 0.9, 0.1, np.zeros(2), np.zeros(2))
    request = PlanRequest(
        0.0, np.zeros(2), np.zeros(2), np.zeros(2), np.array([0.1, 0.1]), np.zeros((2, 2)), np.ones(2)
    )
    with pytest.raises(SplineError, match="piece durations must be > 0"):
        build_plan(request, JointLimits.unlimited(2), 0.9, 0.1)
    wrong = PlanRequest(0.0, np.zeros(3), np.zeros(2), np.zeros(2), np.array([0.1]), np.zeros((1, 2)), np.ones(1))
    with pytest.raises(SplineError, match=r"q, qd and qdd must be \(2,\)"):
        build_plan(wrong, JointLimits.unlimited(2), 0.9, 0.1)


@settings(max_examples=100, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31), joints=st.integers(1, 14), moving=st.booleans())
def test_compiled_ptp_equals_the_numpy_ptp(seed: int, joints: int, moving: bool) -> None:
    rng = np.random.default_rng(seed)
    lim = JointLimits(
        np.full(joints, -2.0),
        np.full(joints, 2.0),
        rng.uniform(0.5, 5, joints),
        rng.uniform(2, 40, joints),
        rng.uniform(20, 400, joints),
    )
    q0, qf = rng.uniform(-2, 2, (2, joints))
    v0 = rng.uniform(-0.8, 0.8, joints) * lim.velocity * moving
    a0 = rng.uniform(-0.8, 0.8, joints) * lim.acceleration * moving
    new, old = plan_ptp(1.0, q0, qf, lim, v0, a0, 0.005), numpy_plan_ptp(1.0, q0, qf, lim, v0, a0, 0.005)
    assert new.duration == pytest.approx(old.duration, rel=REL)
    _close(new.coeffs, old.coeffs)
    assert new.max_ratio(lim) == pytest.approx(old.max_ratio(lim), rel=REL)
    if old.max_ratio(lim) <= 1.0 + 1e-9:  # no feasible move (the scan gave up): a meaningless 1e6 s polynomial
        for x, y in zip(new.position_range(), old.position_range(), strict=True):
            _close(x, y)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(roots=st.lists(st.floats(-1.5, 2.5), min_size=1, max_size=5), scale=st.floats(-100, 100).filter(bool))
def test_real_roots_find_every_sign_change_inside_the_interval(roots: list[float], scale: float) -> None:
    coeffs = scale * np.polynomial.polynomial.polyfromroots(roots)
    out = np.empty(len(coeffs) - 1)
    found = np.sort(out[: real_roots(coeffs, 0.0, 1.0, out)])
    # simple roots well inside (0, 1) are found to near machine precision; clustered ones may merge
    distinct = sorted(r for r in roots if 1e-6 < r < 1 - 1e-6 and sum(abs(r - s) < 1e-6 for s in roots) % 2 == 1)
    if all(abs(a - b) > 1e-3 for a, b in zip(distinct, distinct[1:])):
        assert len(found) >= len(distinct)
        for r in distinct:
            assert np.min(np.abs(found - r)) < 1e-6
    assert np.all((found > 0.0) & (found < 1.0))


def test_a_plan_from_just_beyond_a_limit_may_not_go_further_out() -> None:
    """Start at the upper limit plus the round-off tolerance, held targets 0.5e-9 further: out of range for the
    compiled and the numpy planner alike (a tolerance added on top of the start let such plans ratchet out)."""
    lim = ALOHA_LIKE
    q0 = lim.upper - np.array([0.0, 0.1, 0.1, 0.1])
    q0[0] += 1e-9
    targets = np.tile(q0, (3, 1))
    targets[:, 0] += 0.5e-9
    request = PlanRequest(0.0, q0, np.zeros(4), np.zeros(4), np.array([0.04, 0.08, 0.12]), targets, np.ones(3))
    plan = build_plan(request, lim, 0.5, 0.04)
    assert plan.feasible and not plan.in_range
    _assert_same_plan(request, lim, 0.5, 0.04)
