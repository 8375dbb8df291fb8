"""Spec §1/§2 properties of one plan: H1-H7, H11-H13."""

import numpy as np
import pytest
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


def test_h1_matrix_identities_and_energy():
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
    # m^T A m equals the bending energy of a piecewise-linear acceleration.
    m = RNG.normal(size=8)
    dense_t = np.linspace(0, t[-1], 200_001)
    acc = np.interp(dense_t, t, m)
    energy = np.sum((acc[1:] ** 2 + acc[:-1] ** 2) / 2 * np.diff(dense_t))
    assert m @ a @ m == pytest.approx(energy, rel=1e-6)


def test_h2_interpolating_limit_equals_clamped_cubic_spline():
    intervals, data, v0, _ = random_plan(joints=2)
    v_end = RNG.normal(size=2)
    sol = solve_smoothing_spline(intervals, data, np.ones(10), 1.0, 1.0, v0, np.zeros(2), v_end,
                                 constrain_acceleration=False)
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
    sol = solve_smoothing_spline(np.diff(t), y[:, None], np.ones(12), mu, lam ** (1 / 3),
                                 np.array([v0]), np.zeros(1), np.array([v_end]), np.zeros(1))
    assert np.allclose(sol.values[:, 0], ref(t), atol=1e-9)
    assert np.allclose(sol.accelerations[:, 0], ref(t, 2), atol=1e-8)


def test_h4_paper_identities_eq7_eq9():
    intervals = RNG.uniform(0.5, 2.0, 8)
    a, c = dense_matrices(intervals)
    q = RNG.normal(size=9)
    lam = 0.7
    s7 = q - lam * c.T @ np.linalg.solve(a + lam * c @ c.T, c @ q)
    g = np.linalg.solve(a + lam * c @ c.T, c @ q)
    m8 = np.linalg.solve(a, c @ q - lam * c @ c.T @ g)
    assert np.allclose(m8, g, atol=1e-9)  # both forms of eq. (8) with A_bar = A, W = I
    # eq. (7) is the stationary point of |S - Q|^2 + lam (C S)^T A^-1 (C S).
    hess = np.eye(9) + lam * c.T @ np.linalg.solve(a, c)
    assert np.allclose(np.linalg.solve(hess, q), s7, atol=1e-9)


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
        solve_smoothing_spline(np.array([1.0, 0.0, 1.0]), np.zeros((4, 1)), np.ones(4), 0.5, 1.0, np.zeros(1), np.zeros(1))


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
