"""Spec §1/§2 properties of one plan: H1-H7, H11-H13.

H1/H4 check the project's banded solver against independent dense references (the KKT system of
``kkt_reference`` and the paper's closed form) over hypothesis-random plans, not the references alone.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicSpline, make_smoothing_spline

from tests.trajectory.kkt_reference import dense_matrices, kkt_solve
from tests.trajectory.plan_reference import reference_spline
from uttg_collect.trajectory.cubic_trajectory import CubicTrajectory
from uttg_collect.trajectory.smoothing_spline import SplineError, smoothing_lambda, solve_smoothing_spline

RNG = np.random.default_rng(1234)


def random_plan(n=9, joints=3, t_in=1.0):
    intervals = RNG.uniform(0.5, 2.0, n) * t_in
    data = RNG.normal(size=(n + 1, joints))
    return intervals, data, RNG.normal(size=joints), RNG.normal(size=joints)


def hard_start(n):
    p = np.ones(n + 1)
    p[0] = 0.0
    return p


#: one random plan: (intervals, data (N+1, J), p = 1/w with p_0 = 0 or not, mu, T_ref, v0, a0, v_end, a_end)
finite = st.floats(-2.0, 2.0, allow_nan=False)


@st.composite
def plans(draw: st.DrawFn, hard_start_only: bool = False) -> dict[str, np.ndarray | float]:
    n = draw(st.integers(2, 14))
    joints = draw(st.integers(1, 4))
    t_ref = draw(st.sampled_from([1 / 50, 1 / 30, 0.1, 1.0]))
    intervals = np.array(draw(st.lists(st.floats(0.3, 3.0), min_size=n, max_size=n))) * t_ref
    data = np.array(draw(st.lists(st.lists(finite, min_size=joints, max_size=joints), min_size=n + 1, max_size=n + 1)))
    p = np.array(draw(st.lists(st.sampled_from([0.3, 1.0, 3.0, 10.0]), min_size=n + 1, max_size=n + 1)))
    if hard_start_only or draw(st.booleans()):
        p[0] = 0.0
    vec = st.lists(finite, min_size=joints, max_size=joints).map(np.array)
    return {
        "intervals": intervals,
        "data": data,
        "p": p,
        "mu": draw(st.floats(0.3, 0.9999)),
        "t_ref": t_ref,
        "v0": draw(vec),
        "a0": draw(vec) / t_ref,
        "v_end": draw(vec),
        "a_end": draw(vec) / t_ref,
    }


def _close(actual: np.ndarray, expected: np.ndarray, rel: float = 1e-9, scale: float | None = None) -> None:
    """Equal to ``rel`` of the solution's own scale (the data are O(1), accelerations O(1/T_ref^2))."""
    scale = max(1.0, float(np.abs(expected).max())) if scale is None else scale
    assert float(np.abs(actual - expected).max()) <= rel * scale


def test_h1_reference_matrices_identities() -> None:
    """The oracle's A and C (spec §1.2) have the structure the solver's banded form assumes."""
    intervals = RNG.uniform(0.5, 2.0, 7)
    a, c = dense_matrices(intervals)
    t = np.concatenate([[0], np.cumsum(intervals)])
    assert np.all(np.linalg.eigvalsh(a) > 0)
    assert np.allclose(np.triu(a, 2), 0) and np.allclose(np.triu(c, 2), 0)
    assert np.allclose(c, c.T)
    assert np.allclose(c @ np.ones(8), 0, atol=1e-12)
    expected = np.zeros(8)
    expected[0], expected[-1] = 1.0, -1.0
    assert np.allclose(c @ t, expected, atol=1e-12)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(plan=plans(hard_start_only=True))
def test_h1_solver_is_the_constrained_optimum_and_its_energy_is_mAm(plan: dict) -> None:
    """The project's banded solution equals the dense KKT optimum of the same objective (all boundary
    conditions on); the CubicTrajectory built from it is C1 at every knot with the prescribed end
    velocities and accelerations, and its bending energy (exact 2-point Gauss quadrature of its own
    acceleration) equals m^T A m."""
    intervals, data, p = plan["intervals"], plan["data"], plan["p"]
    sol = solve_smoothing_spline(
        intervals, data, p, plan["mu"], plan["t_ref"], plan["v0"], plan["a0"], plan["v_end"], plan["a_end"]
    )
    weights = np.where(p > 0, 1.0 / np.where(p > 0, p, 1.0), 1.0)  # w_0 is unused (the start is hard)
    a, c = dense_matrices(intervals)
    # The oracle works in time units of T_ref (the objective is invariant under that change of unit:
    # velocities scale by T_ref, accelerations by T_ref^2) so its dense KKT system is well conditioned.
    tr = plan["t_ref"]
    for j in range(data.shape[1]):
        s, m = kkt_solve(
            intervals / tr,
            data[:, j],
            weights,
            plan["mu"],
            1.0,
            plan["v0"][j] * tr,
            plan["a0"][j] * tr**2,
            plan["v_end"][j] * tr,
            plan["a_end"][j] * tr**2,
        )
        _close(sol.values[:, j], s)
        _close(sol.accelerations[:, j] * tr**2, m)

    traj = CubicTrajectory(0.0, sol)
    t = sol.times
    span = max(1.0, float(np.abs(sol.accelerations).max()) * plan["t_ref"])
    eps = 1e-9 * plan["t_ref"]
    for k, tk in enumerate(t):
        left = traj.state(tk - eps)[1] if k > 0 else plan["v0"]
        right = traj.state(tk + eps)[1] if k < len(t) - 1 else plan["v_end"]
        assert np.abs(left - right).max() <= 1e-6 * span  # C1 (and v0 / v_end at the ends)
    acc_scale = max(1.0, float(np.abs(sol.accelerations).max()))
    _close(traj.state(0.0)[2], plan["a0"], rel=1e-9, scale=acc_scale)
    _close(traj.state(t[-1] - eps)[2], plan["a_end"], rel=1e-6, scale=acc_scale)
    nodes = 0.5 + np.array([-0.5, 0.5]) / np.sqrt(3.0)
    for j in range(data.shape[1]):
        energy = 0.0
        for k, dt in enumerate(intervals):
            acc = np.array([traj.state(t[k] + x * dt)[2][j] for x in nodes])
            energy += 0.5 * dt * float(np.sum(acc**2))
        m = sol.accelerations[:, j]
        assert energy == pytest.approx(float(m @ a @ m), rel=1e-9, abs=1e-12)


def test_h2_interpolating_limit_equals_clamped_cubic_spline():
    intervals, data, v0, _ = random_plan(joints=2)
    v_end = RNG.normal(size=2)
    sol = solve_smoothing_spline(
        intervals, data, np.ones(10), 1.0, 1.0, v0, np.zeros(2), v_end, constrain_acceleration=False
    )
    assert np.allclose(sol.values, data, atol=1e-12)
    t = sol.times
    for j in range(2):
        ref = CubicSpline(t, data[:, j], bc_type=((1, v0[j]), (1, v_end[j])))
        assert np.allclose(sol.accelerations[:, j], ref(t, 2), atol=1e-9)
    traj = CubicTrajectory(0.0, sol)
    probe = RNG.uniform(0, t[-1], 50)
    dense = np.array([traj.state(x)[0] for x in probe])
    assert np.allclose(dense[:, 0], CubicSpline(t, data[:, 0], bc_type=((1, v0[0]), (1, v_end[0])))(probe), atol=1e-9)


def test_h3_natural_smoothing_spline_matches_scipy():
    t = np.sort(RNG.uniform(0, 10, 12))
    t[0] = 0.0
    y = np.sin(t) + 0.1 * RNG.normal(size=12)
    lam = 0.3
    ref = make_smoothing_spline(t, y, lam=lam)
    # Pinning the end velocities at the natural optimum's own values leaves that optimum unchanged.
    v0, v_end = ref(t[0], 1), ref(t[-1], 1)
    mu = 0.5  # lambda = (1 - mu)/mu * T_ref^3 = T_ref^3
    sol = solve_smoothing_spline(
        np.diff(t),
        y[:, None],
        np.ones(12),
        mu,
        lam ** (1 / 3),
        np.array([v0]),
        np.zeros(1),
        np.array([v_end]),
        np.zeros(1),
    )
    assert np.allclose(sol.values[:, 0], ref(t), atol=1e-9)
    assert np.allclose(sol.accelerations[:, 0], ref(t, 2), atol=1e-8)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(plan=plans())
def test_h4_solver_matches_the_paper_closed_form_eq7_eq8(plan: dict) -> None:
    """Without the acceleration conditions the optimum has the closed form of eq. (7)/(8), generalised
    to weights and end velocities:  (A + lambda C P C) m = C Q + D,  S = Q - lambda P C m.

    The project's banded solver must give exactly that (dense numpy solve here), to 1e-9 relative.
    """
    intervals, data, p, mu, t_ref = plan["intervals"], plan["data"], plan["p"], plan["mu"], plan["t_ref"]
    sol = solve_smoothing_spline(
        intervals, data, p, mu, t_ref, plan["v0"], np.zeros(data.shape[1]), plan["v_end"], constrain_acceleration=False
    )
    # In time units of T_ref (lambda = (1 - mu) / mu, velocities x T_ref, accelerations x T_ref^2): the
    # same optimum, and a well-conditioned dense system.
    a, c = dense_matrices(intervals / t_ref)
    lam = (1.0 - mu) / mu
    d = np.zeros((len(p), data.shape[1]))
    d[0], d[-1] = -plan["v0"] * t_ref, plan["v_end"] * t_ref
    m = np.linalg.solve(a + lam * c @ np.diag(p) @ c, c @ data + d)
    s7 = data - lam * np.diag(p) @ c @ m
    _close(sol.accelerations * t_ref**2, m)
    _close(sol.values, s7)
    # eq. (7) is the stationary point of |S - Q|^2_W + lambda (C S + D)^T A^-1 (C S + D): zero gradient.
    if np.all(p > 0):
        values = sol.values
        grad = np.diag(1.0 / p) @ (values - data) + lam * c @ np.linalg.solve(a, c @ values + d)
        assert float(np.abs(grad).max()) <= 1e-8 * max(1.0, float(np.abs(data).max()) / float(p.min()))


def test_h4_closed_form_reduces_to_the_paper_eq7_for_w_equal_i() -> None:
    """W = I, D = 0: eq. (7) S = Q - lambda C (A + lambda C C)^-1 C Q and the solver agree to 1e-12."""
    intervals = RNG.uniform(0.5, 2.0, 8)
    a, c = dense_matrices(intervals)
    q = RNG.normal(size=(9, 2))
    mu, t_ref = 0.6, 1.3
    lam = (1.0 - mu) / mu * t_ref**3
    s7 = q - lam * c.T @ np.linalg.solve(a + lam * c @ c.T, c @ q)
    sol = solve_smoothing_spline(
        intervals, q, np.ones(9), mu, t_ref, np.zeros(2), np.zeros(2), constrain_acceleration=False
    )
    np.testing.assert_allclose(sol.values, s7, rtol=0, atol=1e-12)


@pytest.mark.parametrize("mu", [0.5, 0.9, 0.999, 1 - 1e-10, 1.0])
def test_h5_banded_solution_equals_dense_kkt(mu):
    intervals, data, v0, a0 = random_plan()
    sol = solve_smoothing_spline(intervals, data, hard_start(9), mu, 1.0, v0, a0)
    for j in range(data.shape[1]):
        s, m = kkt_solve(intervals, data[:, j], np.ones(10), mu, 1.0, v0[j], a0[j])
        assert np.allclose(sol.values[:, j], s, atol=1e-9)
        assert np.allclose(sol.accelerations[:, j], m, atol=1e-9)


@pytest.mark.parametrize("mu", [0.5, 0.999])
def test_h6_h7_boundary_conditions_and_c2_inside(mu):
    intervals, data, v0, a0 = random_plan(t_in=1 / 30)
    sol = solve_smoothing_spline(intervals, data, hard_start(9), mu, 1 / 30, v0, a0)
    traj = CubicTrajectory(0.0, sol)
    q, qd, qdd = traj.state(1e-15)
    assert np.array_equal(sol.values[0], data[0])
    assert np.allclose(qd, v0, atol=1e-9) and np.allclose(qdd, a0, atol=1e-9)
    end = sol.times[-1]
    _, qd_end, qdd_end = traj.state(end - 1e-13)
    assert np.allclose(qd_end, 0, atol=1e-8) and np.allclose(qdd_end, 0, atol=1e-7)
    for tk in sol.times[1:-1]:
        left, right = traj.state(tk - 1e-12), traj.state(tk + 1e-12)
        for k in range(3):
            assert np.allclose(left[k], right[k], atol=1e-6)
    # Jerk is constant on each piece.
    k = 3
    a, b = sol.times[k] + 1e-4, sol.times[k + 1] - 1e-4
    assert np.allclose(traj.jerk(a), traj.jerk(b))


def test_h11_joints_are_independent():
    intervals, data, v0, a0 = random_plan(joints=4)
    together = solve_smoothing_spline(intervals, data, hard_start(9), 0.7, 1.0, v0, a0)
    for j in range(4):
        alone = solve_smoothing_spline(intervals, data[:, [j]], hard_start(9), 0.7, 1.0, v0[[j]], a0[[j]])
        assert np.allclose(alone.values[:, 0], together.values[:, j], atol=1e-12)
    perm = [2, 0, 3, 1]
    permuted = solve_smoothing_spline(intervals, data[:, perm], hard_start(9), 0.7, 1.0, v0[perm], a0[perm])
    assert np.allclose(permuted.values, together.values[:, perm], atol=1e-12)


def test_h12_replanning_at_a_knot_reproduces_the_remainder():
    intervals, data, v0, a0 = random_plan(n=10, joints=2)
    mu = 0.999
    first = solve_smoothing_spline(intervals, data, hard_start(10), mu, 1.0, v0, a0)
    traj = CubicTrajectory(0.0, first)
    t1 = first.times[1]
    q1, qd1, qdd1 = traj.state(t1 + 1e-15)
    rest = data[1:].copy()
    rest[0] = q1
    second = solve_smoothing_spline(intervals[1:], rest, hard_start(9), mu, 1.0, qd1, qdd1)
    assert np.allclose(second.values, first.values[1:], atol=1e-9)
    assert np.allclose(second.accelerations, first.accelerations[1:], atol=1e-8)


def test_h13_affine_invariance():
    intervals, data, v0, a0 = random_plan()
    base = solve_smoothing_spline(intervals, data, hard_start(9), 0.6, 1.0, v0, a0)
    shifted = solve_smoothing_spline(intervals, data + 2.5, hard_start(9), 0.6, 1.0, v0, a0)
    assert np.allclose(shifted.values, base.values + 2.5, atol=1e-12)
    assert np.allclose(shifted.accelerations, base.accelerations, atol=1e-10)
    scaled = solve_smoothing_spline(intervals, 3 * data, hard_start(9), 0.6, 1.0, 3 * v0, 3 * a0)
    assert np.allclose(scaled.values, 3 * base.values, atol=1e-11)
    assert np.allclose(scaled.accelerations, 3 * base.accelerations, atol=1e-10)


def test_lambda_normalization_and_bad_input():
    assert smoothing_lambda(0.5, 1 / 30) == pytest.approx((1 / 30) ** 3)
    with pytest.raises(SplineError, match="mu"):
        smoothing_lambda(0.0, 1.0)
    with pytest.raises(SplineError, match="at least 2 pieces"):
        solve_smoothing_spline(np.ones(1), np.zeros((2, 1)), np.ones(2), 0.5, 1.0, np.zeros(1), np.zeros(1))
    with pytest.raises(SplineError, match="> 0"):
        solve_smoothing_spline(
            np.array([1.0, 0.0, 1.0]), np.zeros((4, 1)), np.ones(4), 0.5, 1.0, np.zeros(1), np.zeros(1)
        )


def test_position_range_is_exact():
    intervals, data, v0, a0 = random_plan(joints=2)
    traj = CubicTrajectory(0.0, solve_smoothing_spline(intervals, data, hard_start(9), 0.8, 1.0, v0, a0))
    dense = traj.sample(np.linspace(0, traj.duration, 400_001))
    lo, hi = traj.position_range()
    assert np.allclose(lo, dense.min(axis=0), atol=1e-8) and np.allclose(hi, dense.max(axis=0), atol=1e-8)


def test_stays_within_agrees_with_the_exact_position_range():
    """The fast position-limit verdict equals checking ``position_range`` against the same bounds."""
    for trial in range(60):
        intervals, data, v0, a0 = random_plan(joints=3)
        if trial % 3 == 0:
            data[:, 1] = 0.0  # a joint parked (like a gripper at its limit)
            v0[1] = a0[1] = 0.0
        traj = CubicTrajectory(0.0, solve_smoothing_spline(intervals, data, hard_start(9), 0.8, 1.0, v0, a0))
        lo, hi = traj.position_range()
        for margin in (-1e-3, -1e-12, 0.0, 1e-12, 1e-3):
            lower, upper = lo - margin, hi + margin
            expected = bool(np.all(lo >= lower) and np.all(hi <= upper))
            assert traj.stays_within(lower, upper) == expected
            # only one side tight
            assert traj.stays_within(lo - 1.0, upper) == bool(np.all(hi <= upper))


@pytest.mark.parametrize("joints", [1, 2, 3, 14])
def test_every_plan_shape_matches_the_reference_spline(joints):
    """The joint-major flat layout has no shape-specific corner (e.g. a numpy in-place bug at 8 knots)."""
    rng = np.random.default_rng(joints)
    for n in range(2, 18):
        intervals = rng.uniform(0.02, 0.1, n)
        data = rng.normal(size=(n + 1, joints))
        p = rng.choice([1.0, 0.3, 10.0], n + 1)
        p[0] = 0.0
        v0, a0 = rng.normal(size=joints), rng.normal(size=joints)
        for mu in (0.5, 0.999):
            _, values, accelerations = reference_spline(intervals, data, p, mu, 0.04, v0, a0)
            sol = solve_smoothing_spline(intervals, data, p, mu, 0.04, v0, a0)
            assert np.abs(sol.values - values).max() <= 1e-10 * np.abs(values).max()
            assert np.abs(sol.accelerations - accelerations).max() <= 1e-10 * np.abs(accelerations).max()
