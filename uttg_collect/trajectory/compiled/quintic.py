"""The PTP quintic's kernels (spec §4): coefficients, exact peaks against the limits, the shortest feasible
synchronized duration and the exact position range. Coefficients are ``(6, J)``, power basis in local time."""

from __future__ import annotations

import numpy as np

from uttg_collect.trajectory.compiled.jit import kernel
from uttg_collect.trajectory.compiled.roots import polyval, real_roots
from uttg_collect.trajectory.types import FloatArray

# Peak factors of the rest-to-rest quintic sigma(u) = 10u^3 - 15u^4 + 6u^5.
VEL_PEAK = 15.0 / 8.0
ACC_PEAK = 10.0 / np.sqrt(3.0)
JERK_PEAK = 60.0
DURATION_TOLERANCE = 1e-4
FEASIBLE = 1.0 + 1e-9
SCAN_STEPS = 60
SCAN_GROWTH = 1.25


@kernel
def rest_to_rest_duration(
    q0: FloatArray, qf: FloatArray, velocity: FloatArray, acceleration: FloatArray, jerk: FloatArray, floor: float
) -> float:
    """Minimal synchronized duration of the rest-to-rest quintic, at least ``floor``."""
    duration = max(floor, 0.0)
    for j in range(q0.shape[0]):
        dist = abs(qf[j] - q0[j])
        duration = max(duration, VEL_PEAK * dist / velocity[j])
        duration = max(duration, np.sqrt(ACC_PEAK * dist / acceleration[j]))
        duration = max(duration, np.cbrt(JERK_PEAK * dist / jerk[j]))
    return duration


@kernel
def coefficients(q0: FloatArray, v0: FloatArray, a0: FloatArray, qf: FloatArray, t: float) -> FloatArray:
    """``(6, J)`` coefficients of the quintic from ``(q0, v0, a0)`` to ``(qf, 0, 0)`` in time ``t``."""
    c = np.empty((6, q0.shape[0]))
    for j in range(q0.shape[0]):
        h = qf[j] - q0[j]
        c[0, j] = q0[j]
        c[1, j] = v0[j]
        c[2, j] = a0[j] / 2.0
        c[3, j] = (20 * h - 12 * v0[j] * t - 3 * a0[j] * t**2) / (2 * t**3)
        c[4, j] = (-30 * h + 16 * v0[j] * t + 3 * a0[j] * t**2) / (2 * t**4)
        c[5, j] = (12 * h - 6 * v0[j] * t - a0[j] * t**2) / (2 * t**5)
    return c


@kernel
def _peak_abs(p: FloatArray, duration: float, roots: FloatArray) -> float:
    """``max |p|`` on ``[0, duration]``: the endpoints and the stationary points inside."""
    degree = p.shape[0] - 1
    derivative = np.empty(degree)
    for i in range(degree):
        derivative[i] = p[i + 1] * (i + 1)
    peak = max(abs(polyval(p, degree, 0.0)), abs(polyval(p, degree, duration)))
    for i in range(real_roots(derivative, 0.0, duration, roots)):
        peak = max(peak, abs(polyval(p, degree, roots[i])))
    return peak


@kernel
def max_ratio(
    c: FloatArray, duration: float, velocity: FloatArray, acceleration: FloatArray, jerk: FloatArray
) -> float:
    """Largest peak / limit over joints of velocity, acceleration and jerk."""
    ratio = 0.0
    roots = np.empty(5)
    for j in range(c.shape[1]):
        v = np.array([c[1, j], 2 * c[2, j], 3 * c[3, j], 4 * c[4, j], 5 * c[5, j]])
        a = np.array([2 * c[2, j], 6 * c[3, j], 12 * c[4, j], 20 * c[5, j]])
        k = np.array([6 * c[3, j], 24 * c[4, j], 60 * c[5, j]])
        ratio = max(ratio, _peak_abs(v, duration, roots) / velocity[j])
        ratio = max(ratio, _peak_abs(a, duration, roots) / acceleration[j])
        ratio = max(ratio, _peak_abs(k, duration, roots) / jerk[j])
    return ratio


@kernel
def position_range(c: FloatArray, duration: float) -> tuple[FloatArray, FloatArray]:
    """Exact per-joint minimum and maximum position over ``[0, duration]``."""
    joints = c.shape[1]
    lo, hi = np.empty(joints), np.empty(joints)
    roots = np.empty(5)
    for j in range(joints):
        p = np.ascontiguousarray(c[:, j])
        velocity = np.array([p[1], 2 * p[2], 3 * p[3], 4 * p[4], 5 * p[5]])
        lo[j] = hi[j] = polyval(p, 5, 0.0)
        end = polyval(p, 5, duration)
        lo[j], hi[j] = min(lo[j], end), max(hi[j], end)
        for i in range(real_roots(velocity, 0.0, duration, roots)):
            value = polyval(p, 5, roots[i])
            lo[j], hi[j] = min(lo[j], value), max(hi[j], value)
    return lo, hi


@kernel
def shortest_duration(
    q0: FloatArray,
    v0: FloatArray,
    a0: FloatArray,
    qf: FloatArray,
    velocity: FloatArray,
    acceleration: FloatArray,
    jerk: FloatArray,
    t_lo: float,
) -> float:
    """Shortest duration from ``t_lo`` at which the quintic from a moving start is within the limits.

    Feasibility is not monotone in the duration: scan a geometric grid, then bisect the first feasible
    bracket (to ``DURATION_TOLERANCE``). After ``SCAN_STEPS`` infeasible steps the last duration is returned."""
    previous, duration = -1.0, t_lo
    for step in range(SCAN_STEPS + 1):
        if step == SCAN_STEPS:
            return duration
        if max_ratio(coefficients(q0, v0, a0, qf, duration), duration, velocity, acceleration, jerk) <= FEASIBLE:
            break
        previous, duration = duration, duration * SCAN_GROWTH
    if previous < 0.0:
        return duration
    lo, hi = previous, duration
    while hi - lo > DURATION_TOLERANCE:
        mid = 0.5 * (lo + hi)
        if max_ratio(coefficients(q0, v0, a0, qf, mid), mid, velocity, acceleration, jerk) <= FEASIBLE:
            hi = mid
        else:
            lo = mid
    return hi


@kernel
def plan_move(
    q0: FloatArray,
    v0: FloatArray,
    a0: FloatArray,
    qf: FloatArray,
    velocity: FloatArray,
    acceleration: FloatArray,
    jerk: FloatArray,
    min_duration: float,
) -> tuple[float, FloatArray, float, FloatArray, FloatArray]:
    """The whole PTP move in one call (one kernel to load per process, not five): its duration (the
    rest-to-rest bound, at least ``min_duration`` and 1 ms, then the feasibility scan from a moving start),
    coefficients, peak/limit ratio and exact position range."""
    duration = max(rest_to_rest_duration(q0, qf, velocity, acceleration, jerk, min_duration), 1e-3)
    moving = False
    for j in range(q0.shape[0]):
        moving = moving or v0[j] != 0.0 or a0[j] != 0.0
    if moving:
        duration = shortest_duration(q0, v0, a0, qf, velocity, acceleration, jerk, duration)
    c = coefficients(q0, v0, a0, qf, duration)
    lo, hi = position_range(c, duration)
    return duration, c, max_ratio(c, duration, velocity, acceleration, jerk), lo, hi
