"""Straightforward reference of one time-scaled plan: the oracle for the optimized planner.

This is the planner as first written (before the planning-time work of issue #2), kept deliberately plain:
both banded Cholesky factorizations and every product rebuilt per refit, peaks and ratios per joint and
piece, position limits from the cheap bound and then the exact range. ``tests/trajectory`` checks the
optimized ``build_plan`` against it to ~1e-10, and ``scripts/bench_plan.py`` times both side by side.
Only ``PlanRequest``, ``BuiltPlan``-like fields and ``JointLimits`` are shared with the library.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.plan_builder import PlanRequest

# The constants of the planner at the time the reference was frozen.
TOLERANCE = 1e-6
MAX_LOCAL_STEP = 1.5
OVERSHOOT = 1.05
LOCAL_ITERATIONS = 6
GLOBAL_ITERATIONS = 12
MIN_GLOBAL_STEP = 1.15
MAX_STRETCH = 20.0
MIN_PIECES = 4
TAIL_WEIGHT = 0.1


@dataclass(frozen=True)
class ReferencePlan:
    times: np.ndarray  # knot times relative to the plan start (N+1,)
    values: np.ndarray  # (N+1, J)
    accelerations: np.ndarray  # (N+1, J)
    knot_times: np.ndarray  # absolute times of the requested targets (K,)
    feasible: bool
    in_range: bool
    max_ratio: float
    iterations: int


def _tri(diag: np.ndarray, off: np.ndarray, x: np.ndarray) -> np.ndarray:
    out = diag[:, None] * x
    out[:-1] += off[:, None] * x[1:]
    out[1:] += off[:, None] * x[:-1]
    return out


def reference_spline(intervals, data, p, mu, t_ref, v0, a0):
    """Spec §1.6, rest at the end: returns ``(times, values, accelerations)``."""
    n, num_joints = intervals.shape[0], data.shape[1]
    lam = (1.0 - mu) / mu * t_ref**3
    a_diag = np.empty(n + 1)
    a_diag[0], a_diag[-1] = intervals[0] / 3.0, intervals[-1] / 3.0
    a_diag[1:-1] = (intervals[:-1] + intervals[1:]) / 3.0
    a_off = intervals / 6.0
    c_off = 1.0 / intervals
    c_diag = np.empty(n + 1)
    c_diag[0], c_diag[-1] = -c_off[0], -c_off[-1]
    c_diag[1:-1] = -(c_off[:-1] + c_off[1:])
    cpc_0 = c_diag**2 * p
    cpc_0[1:] += c_off**2 * p[:-1]
    cpc_0[:-1] += c_off**2 * p[1:]
    cpc_1 = c_off * (c_diag[:-1] * p[:-1] + c_diag[1:] * p[1:])
    cpc_2 = c_off[:-1] * p[1:-1] * c_off[1:]
    m_band = np.zeros((3, n + 1))
    m_band[2] = a_diag + lam * cpc_0
    m_band[1, 1:] = a_off + lam * cpc_1
    m_band[0, 2:] = lam * cpc_2
    a_band = np.zeros((2, n + 1))
    a_band[1], a_band[0, 1:] = a_diag, a_off
    m_chol, info_m = lapack.dpbtrf(m_band)
    a_chol, info_a = lapack.dpbtrf(a_band)
    assert info_m == 0 and info_a == 0
    rhs = np.zeros((n + 1, num_joints + 2))
    rhs[:, :num_joints] = _tri(c_diag, c_off, data)
    rhs[0, :num_joints] -= v0
    rhs[0, num_joints] = 1.0
    rhs[-1, num_joints + 1] = 1.0
    sol_m = lapack.dpbtrs(m_chol, rhs)[0]
    m_free, y = sol_m[:, :num_joints], sol_m[:, num_joints:]
    rhs_a = np.zeros((n + 1, 4))
    rhs_a[0, 0] = rhs_a[-1, 1] = 1.0
    rhs_a[:, 2:] = _tri(c_diag, c_off, p[:, None] * _tri(c_diag, c_off, y))
    sol_a = lapack.dpbtrs(a_chol, rhs_a)[0]
    z, x = sol_a[:, :2], sol_a[:, 2:]
    k_mat = x[[0, -1]] / mu
    residual = m_free[[0, -1]] - np.vstack([a0, np.zeros(num_joints)])
    kappa = np.linalg.solve(k_mat, residual)
    accelerations = m_free - (x @ kappa) / mu
    values = (
        data
        - lam * p[:, None] * _tri(c_diag, c_off, accelerations)
        - (p[:, None] * _tri(c_diag, c_off, z)) @ kappa / mu
    )
    return np.concatenate([[0.0], np.cumsum(intervals)]), values, accelerations


def _coefficients(times, values, accelerations):
    dt = np.diff(times)[:, None]
    b = (values[1:] - values[:-1]) / dt - dt * (2.0 * accelerations[:-1] + accelerations[1:]) / 6.0
    return dt, b, (accelerations[1:] - accelerations[:-1]) / dt


def reference_ratios(times, values, accelerations, limits: JointLimits, use_jerk, v0, a0) -> np.ndarray:
    """Per piece and joint: peak |velocity| (end and interior), |acceleration| at the end, |jerk|; worst ratio."""
    dt, b, j = _coefficients(times, values, accelerations)
    m = accelerations[:-1]
    velocity = np.abs(b + m * dt + 0.5 * j * dt**2)
    with np.errstate(divide="ignore", invalid="ignore"):
        tau_star = -m / j
        v_star = b - m**2 / (2.0 * j)
    inside = (j != 0) & (tau_star > 0) & (tau_star < dt)
    velocity = np.where(inside, np.maximum(velocity, np.abs(v_star)), velocity)
    v_bound = np.broadcast_to(limits.velocity, velocity.shape).copy()
    a_bound = np.broadcast_to(limits.acceleration, velocity.shape).copy()
    v_bound[0] = np.maximum(v_bound[0], np.abs(v0))
    a_bound[0] = np.maximum(a_bound[0], np.abs(a0))
    ratio = np.maximum(velocity / v_bound, np.sqrt(np.abs(accelerations[1:]) / a_bound))
    if use_jerk:
        ratio = np.maximum(ratio, np.cbrt(np.abs(j) / limits.jerk))
    return ratio.max(axis=1)


def reference_within_limits(intervals, data, p, mu, t_ref, v0, a0, limits: JointLimits, use_jerk=True):
    """Spec §3 time scaling: ``(times, values, accelerations, max_ratio, iterations)``."""
    intervals = np.array(intervals, dtype=float)
    original = float(intervals.sum())
    with np.errstate(invalid="ignore", divide="ignore"):
        speed = (np.abs(np.diff(data, axis=0)) / limits.velocity).max(axis=1) / intervals
    intervals = intervals * np.maximum(np.nan_to_num(speed, nan=0.0) * OVERSHOOT, 1.0)
    unlimited = not (
        np.isfinite(limits.velocity).any()
        or np.isfinite(limits.acceleration).any()
        or (use_jerk and np.isfinite(limits.jerk).any())
    )
    iterations = 0
    while True:
        times, values, acc = reference_spline(intervals, data, p, mu, t_ref, v0, a0)
        if unlimited:
            return times, values, acc, 0.0, iterations
        ratios = reference_ratios(times, values, acc, limits, use_jerk, v0, a0)
        worst = float(ratios.max())
        if (
            worst <= 1.0 + TOLERANCE
            or times[-1] > MAX_STRETCH * original
            or iterations >= LOCAL_ITERATIONS + GLOBAL_ITERATIONS
        ):
            return times, values, acc, worst, iterations
        if iterations < LOCAL_ITERATIONS:
            intervals = intervals * np.where(
                ratios > 1.0 + TOLERANCE, np.minimum(ratios * OVERSHOOT, MAX_LOCAL_STEP), 1.0
            )
        else:
            intervals = intervals * max(worst * OVERSHOOT, MIN_GLOBAL_STEP)
        iterations += 1


def _position_range(times, values, accelerations):
    """Exact per-joint min and max over the plan (knots and interior stationary points)."""
    dt, b, j = _coefficients(times, values, accelerations)
    s, m = values[:-1], accelerations[:-1]
    lo, hi = values.min(axis=0), values.max(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = np.sqrt(np.maximum(m**2 - 2.0 * j * b, 0.0))
        roots = [(-m + disc) / j, (-m - disc) / j, np.where((m != 0) & (j == 0), -b / m, np.nan)]
    for tau in roots:
        ok = np.isfinite(tau) & (tau > 0) & (tau < dt)
        x = np.where(ok, tau, 0.0)
        value = s + x * (b + x * (0.5 * m + x * j / 6.0))
        lo = np.minimum(lo, np.where(ok, value, np.inf).min(axis=0))
        hi = np.maximum(hi, np.where(ok, value, -np.inf).max(axis=0))
    return lo, hi


def reference_build_plan(
    request: PlanRequest,
    limits: JointLimits,
    mu: float,
    t_ref: float,
    inserted_weight: float = 1.0,
    use_jerk: bool = True,
) -> ReferencePlan:
    """Knots, tail and inserted points, time scaling, position-limit check: as ``build_plan`` does."""
    rel = np.concatenate([[0.0], np.asarray(request.knot_times, dtype=float) - request.start_time])
    values = np.vstack([request.q[None, :], request.targets])
    inv_w = np.concatenate([[0.0], 1.0 / np.asarray(request.weights, dtype=float)])
    with np.errstate(invalid="ignore"):
        brake = np.abs(request.qd) / limits.acceleration + limits.acceleration / limits.jerk
    brake = brake[np.isfinite(brake)]
    braking = float(brake.max()) if brake.size else 0.0
    if braking > rel[-1] - rel[-2]:
        rel = np.append(rel, rel[-1] + braking)
        values = np.vstack([values, values[-1]])
        inv_w = np.append(inv_w, 1.0 / TAIL_WEIGHT)
    original = np.ones(len(rel), dtype=bool)
    while len(rel) - 1 < MIN_PIECES:
        k = int(np.argmax(np.diff(rel)))
        rel = np.insert(rel, k + 1, 0.5 * (rel[k] + rel[k + 1]))
        values = np.insert(values, k + 1, 0.5 * (values[k] + values[k + 1]), axis=0)
        inv_w = np.insert(inv_w, k + 1, 1.0 / inserted_weight)
        original = np.insert(original, k + 1, False)
    times, s, m, worst, iterations = reference_within_limits(
        np.diff(rel), values, inv_w, mu, t_ref, request.qd, request.qdd, limits, use_jerk
    )
    lo, hi = _position_range(times, s, m)
    in_range = limits.contains_range(lo, hi, request.q)
    knot_times = request.start_time + times[original][1 : len(request.knot_times) + 1]
    return ReferencePlan(times, s, m, knot_times, worst <= 1.0 + TOLERANCE, in_range, worst, iterations)
