"""Time scaling (spec §3): stretch knot intervals until every piece is within the limits.

The ratio of a piece is ``max_j max(V/v, sqrt(A/a), cbrt(J/j))``, the factor by which exact time scaling must
slow it down. Offending pieces are stretched locally first (a shape-preserving refit), then the whole plan.
The first piece inherits the start state, which no stretching can change: if that is already beyond a limit,
the piece is only asked not to exceed it further. NaN ratios (infinite data) propagate to the caller.
"""

from __future__ import annotations

import numpy as np

from uttg_collect.trajectory.compiled.jit import kernel
from uttg_collect.trajectory.compiled.spline import refit, spline_work
from uttg_collect.trajectory.compiled.status import NAN_STRETCH, NEGATIVE_WEIGHT, NON_POSITIVE_INTERVAL, OK
from uttg_collect.trajectory.limits import ACCELERATION, INV_ACCELERATION, INV_JERK, INV_VELOCITY, VELOCITY
from uttg_collect.trajectory.types import FloatArray

TOLERANCE = 1e-6
MAX_LOCAL_STEP = 1.5
# Refits converge to the limit only asymptotically; aiming a little below it ends the loop in a few steps.
OVERSHOOT = 1.05
LOCAL_ITERATIONS = 6
GLOBAL_ITERATIONS = 12
MIN_GLOBAL_STEP = 1.15
MAX_STRETCH = 20.0  # a plan that needs more is reported infeasible


@kernel
def nan_max(best: float, value: float) -> float:
    """``max`` that keeps NaN, as numpy's reductions do."""
    if best != best or value != value:
        return np.nan
    return value if value > best else best


@kernel
def piece_ratios(
    intervals: FloatArray,
    values: FloatArray,
    accelerations: FloatArray,
    terms: FloatArray,
    use_jerk: bool,
    v0: FloatArray,
    a0: FloatArray,
    out: FloatArray,
) -> None:
    """``out`` ``(N,)``: the slow-down factor each piece needs (``<= 1`` = within the limits).

    Velocity at a piece's end is ``slope + T (m_k + 2 m_{k+1}) / 6``; its interior extremum
    ``v_end - T m_{k+1}^2 / (2 (m_{k+1} - m_k))`` exists iff the acceleration changes sign on the piece. The
    maxima skip NaN; a running sum (NaN if any term is) restores numpy's propagation at the end."""
    n = intervals.shape[0]
    joints = values.shape[1]
    inv_v = np.empty(joints)
    inv_a = np.empty(joints)
    for j in range(joints):  # the first piece's bounds: see the module docstring
        inv_v[j] = 1.0 / max(terms[VELOCITY, j], abs(v0[j]))
        inv_a[j] = 1.0 / max(terms[ACCELERATION, j], abs(a0[j]))
    for k in range(n):
        if k == 1:
            for j in range(joints):
                inv_v[j] = terms[INV_VELOCITY, j]
                inv_a[j] = terms[INV_ACCELERATION, j]
        t = intervals[k]
        inv_t = 1.0 / t
        half, sixth = 0.5 * t, t / 6.0
        worst_v = 0.0
        worst_a = 0.0
        worst_j = 0.0
        total = 0.0
        for j in range(joints):
            m0, m1 = accelerations[k, j], accelerations[k + 1, j]
            dm = m1 - m0
            v_end = (values[k + 1, j] - values[k, j]) * inv_t + (m0 + 2.0 * m1) * sixth
            dip = abs(v_end - m1 * m1 / dm * half) if m0 * m1 < 0.0 else 0.0
            rv = max(abs(v_end), dip) * inv_v[j]
            ra = abs(m1) * inv_a[j]
            rj = abs(dm) * terms[INV_JERK, j] if use_jerk else 0.0
            total += rv + ra + rj
            worst_v = max(worst_v, rv)
            worst_a = max(worst_a, ra)
            worst_j = max(worst_j, rj)
        ratio = max(worst_v, np.sqrt(worst_a))
        jerk = worst_j * inv_t
        # cbrt is a libm call worth a dozen multiplications: skip it where it cannot exceed the ratio
        # (cbrt is monotone and within an ulp: jerk <= ratio^3 (1 - 1e-12) implies cbrt(jerk) < ratio)
        if use_jerk and jerk > ratio * ratio * ratio * (1.0 - 1e-12):
            ratio = max(ratio, np.cbrt(jerk))
        out[k] = ratio if total == total else np.nan


@kernel
def solve_within_limits(
    intervals: FloatArray,
    data: FloatArray,
    p: FloatArray,
    lam: float,
    mu: float,
    v0: FloatArray,
    a0: FloatArray,
    terms: FloatArray,
    limited: bool,
    use_jerk: bool,
    values: FloatArray,
    accelerations: FloatArray,
) -> tuple[int, float, int]:
    """Solve the plan into ``values``/``accelerations`` and stretch ``intervals`` (in place) until every piece
    is within limits, the iterations run out or the plan needs more than ``MAX_STRETCH``.

    Returns ``(status, worst ratio, iterations)``; ``limited`` = some velocity/acceleration (or, with
    ``use_jerk``, jerk) limit is finite."""
    n1, joints = data.shape
    n = n1 - 1
    zeros = np.zeros(joints)
    for k in range(n):
        if not intervals[k] > 0.0:
            return NON_POSITIVE_INTERVAL, intervals[k], 0
    for k in range(n1):
        if p[k] < 0.0:
            return NEGATIVE_WEIGHT, p[k], 0
    original_duration = intervals.sum()
    # Data that itself moves faster than the velocity limit needs at least that much stretch: start there.
    for k in range(n):
        speed = 0.0
        for j in range(joints):
            speed = nan_max(speed, abs(data[k + 1, j] - data[k, j]) * terms[INV_VELOCITY, j])
        stretch = speed / intervals[k] * OVERSHOOT
        if stretch > 1.0:  # NaN (no limit) means no stretch
            intervals[k] *= stretch
    rows, rhs, scratch, pairs = spline_work(n1, joints)
    status = refit(
        intervals, data, p, lam, mu, v0, a0, zeros, zeros, True, values, accelerations, rows, rhs, scratch, pairs
    )
    if status != OK or not limited:
        return status, 0.0, 0
    ratios = np.empty(n)
    threshold = 1.0 + TOLERANCE
    max_duration = MAX_STRETCH * original_duration
    iterations = 0
    while True:
        piece_ratios(intervals, values, accelerations, terms, use_jerk, v0, a0, ratios)
        worst = -np.inf
        for k in range(n):
            worst = nan_max(worst, ratios[k])
        if worst <= threshold or iterations >= LOCAL_ITERATIONS + GLOBAL_ITERATIONS:
            return OK, worst, iterations
        duration = 0.0
        for k in range(n):
            duration += intervals[k]
        if duration > max_duration:
            return OK, worst, iterations
        if iterations < LOCAL_ITERATIONS:
            for k in range(n):
                if ratios[k] > threshold:  # factors in (1, MAX_LOCAL_STEP]: intervals stay valid
                    intervals[k] *= min(ratios[k] * OVERSHOOT, MAX_LOCAL_STEP)
        else:
            factor = worst * OVERSHOOT
            if factor != factor:  # NaN ratios: NaN intervals, which no refit can use
                return NAN_STRETCH, factor, iterations
            factor = max(factor, MIN_GLOBAL_STEP)
            for k in range(n):
                intervals[k] *= factor
        iterations += 1
        status = refit(
            intervals, data, p, lam, mu, v0, a0, zeros, zeros, True, values, accelerations, rows, rhs, scratch, pairs
        )
        if status != OK:
            return status, worst, iterations
