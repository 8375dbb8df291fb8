"""One whole re-plan in a single compiled call: knots, braking tail, inserted points, time scaling, the
piece coefficients and the position-limit verdict (what ``plan_builder.build_plan`` returns)."""

from __future__ import annotations

import numpy as np

from uttg_collect.trajectory.compiled.jit import kernel
from uttg_collect.trajectory.compiled.scaling import solve_within_limits
from uttg_collect.trajectory.compiled.status import OK
from uttg_collect.trajectory.limits import BRAKE_INV_ACCELERATION, BRAKE_RAMP, LOWER, POSITION_TOLERANCE, UPPER
from uttg_collect.trajectory.types import BoolArray, FloatArray

MIN_PIECES = 4  # with fewer, the smoothing spline has no free parameter left and ignores its targets (§1.6)
TAIL_WEIGHT = 0.1


@kernel
def braking_time(qd: FloatArray, terms: FloatArray) -> float:
    """Time to stop from ``qd`` at the acceleration limit plus the jerk ramps (slowest joint; 0 if none
    has a finite acceleration limit)."""
    t = -np.inf
    for j in range(qd.shape[0]):
        value = abs(qd[j]) * terms[BRAKE_INV_ACCELERATION, j] + terms[BRAKE_RAMP, j]
        if value > t:  # NaN-skipping
            t = value
    return t if t > -np.inf else 0.0


@kernel
def knots_of(
    start_time: float,
    q: FloatArray,
    qd: FloatArray,
    knot_times: FloatArray,
    targets: FloatArray,
    weights: FloatArray,
    terms: FloatArray,
    inserted_weight: float,
) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
    """Relative knot times, data, ``p = 1/w`` and which knots were requested: a loosely weighted tail knot
    one braking time after the last when the last interval is too short to stop in (time scaling would
    slow the whole plan down), then midpoints of the longest interval until there are ``MIN_PIECES``."""
    count, joints = targets.shape
    braking = braking_time(qd, terms)
    last_gap = knot_times[count - 1] - start_time - (knot_times[count - 2] - start_time if count >= 2 else 0.0)
    has_tail = braking > last_gap
    size = max(count + 1 + int(has_tail), MIN_PIECES + 1)
    rel = np.empty(size)
    data = np.empty((size, joints))
    p = np.empty(size)
    original = np.zeros(size, dtype=np.bool_)
    used = count + 1
    rel[0], p[0], original[0] = 0.0, 0.0, True
    data[0] = q
    for i in range(count):
        rel[i + 1] = knot_times[i] - start_time
        data[i + 1] = targets[i]
        p[i + 1] = 1.0 / weights[i]
        original[i + 1] = True
    if has_tail:
        rel[used] = rel[used - 1] + braking
        data[used] = data[used - 1]
        p[used] = 1.0 / TAIL_WEIGHT
        original[used] = True
        used += 1
    while used - 1 < MIN_PIECES:  # split the longest interval (earliest on ties) at its midpoint
        k = 0
        for i in range(1, used - 1):
            if rel[i + 1] - rel[i] > rel[k + 1] - rel[k]:
                k = i
        for i in range(used, k + 1, -1):
            rel[i], p[i], original[i] = rel[i - 1], p[i - 1], original[i - 1]
            data[i] = data[i - 1]
        rel[k + 1] = 0.5 * (rel[k] + rel[k + 2])
        data[k + 1] = 0.5 * (data[k] + data[k + 2])
        p[k + 1] = 1.0 / inserted_weight
        original[k + 1] = False
        used += 1
    return rel, data, p, original


@kernel
def _outside(value: float, lower: float, upper: float) -> bool:
    return value < lower or value > upper


@kernel
def stays_within(
    intervals: FloatArray,
    values: FloatArray,
    b: FloatArray,
    accelerations: FloatArray,
    jerk: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
) -> bool:
    """Every position of the plan in ``[lower, upper]``: the knots, then the interior extrema (roots of the
    velocity ``b + m tau + j tau^2 / 2``) of the pieces whose triangle-inequality bound crosses a limit."""
    n1, joints = values.shape
    for k in range(n1):
        for j in range(joints):
            if _outside(values[k, j], lower[j], upper[j]):
                return False
    for k in range(n1 - 1):
        dt = intervals[k]
        for j in range(joints):
            s, bk, m, jk = values[k, j], b[k, j], accelerations[k, j], jerk[k, j]
            reach = ((abs(jk) * (dt / 6.0) + 0.5 * abs(m)) * dt + abs(bk)) * dt
            if not (s - reach < lower[j] or s + reach > upper[j]):
                continue
            disc = np.sqrt(max(m * m - 4.0 * (0.5 * jk) * bk, 0.0))
            for root in range(3):
                if root == 0:
                    tau = (disc - m) / jk
                elif root == 1:
                    tau = (-disc - m) / jk
                elif jk == 0.0 and m != 0.0:
                    tau = -bk / m
                else:
                    continue
                if tau > 0.0 and tau < dt:
                    value = s + tau * (bk + tau * (0.5 * m + tau * jk / 6.0))
                    if _outside(value, lower[j], upper[j]):
                        return False
    return True


@kernel
def build_plan(
    start_time: float,
    q: FloatArray,
    qd: FloatArray,
    qdd: FloatArray,
    knot_times: FloatArray,
    targets: FloatArray,
    weights: FloatArray,
    terms: FloatArray,
    limited: bool,
    use_jerk: bool,
    mu: float,
    lam: float,
    inserted_weight: float,
) -> tuple[int, float, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, bool, int]:
    """The time-scaled plan through the request's knots.

    Returns ``(status, worst ratio, times, values, accelerations, intervals, b, jerk, knot_times, in_range,
    iterations)``: knot times relative to the start ``(N+1,)``, S and m ``(N+1, J)``, piece durations, the
    velocity at each piece's start and its jerk ``(N, J)``, the requested knots' absolute times after
    scaling ``(K,)``. ``status`` is ``OK`` or a failure code of :mod:`.status` (the plan is then meaningless)."""
    count, joints = targets.shape
    rel, data, p, original = knots_of(start_time, q, qd, knot_times, targets, weights, terms, inserted_weight)
    size = rel.shape[0]
    intervals = np.empty(size - 1)
    for k in range(size - 1):
        intervals[k] = rel[k + 1] - rel[k]
    values = np.empty((size, joints))
    accelerations = np.empty((size, joints))
    status, worst, iterations = solve_within_limits(
        intervals, data, p, lam, mu, qd, qdd, terms, limited, use_jerk, values, accelerations
    )
    times = np.empty(size)
    times[0] = 0.0
    for k in range(size - 1):
        times[k + 1] = times[k] + intervals[k]
    dt = np.empty(size - 1)
    b = np.empty((size - 1, joints))
    jerk = np.empty((size - 1, joints))
    for k in range(size - 1):
        dt[k] = times[k + 1] - times[k]
        for j in range(joints):
            m0, m1 = accelerations[k, j], accelerations[k + 1, j]
            b[k, j] = (values[k + 1, j] - values[k, j]) / dt[k] - dt[k] * (2.0 * m0 + m1) / 6.0
            jerk[k, j] = (m1 - m0) / dt[k]
    absolute = np.empty(count)
    found = 0
    for k in range(1, size):
        if original[k] and found < count:
            absolute[found] = start_time + times[k]
            found += 1
    lower = np.empty(joints)
    upper = np.empty(joints)
    for j in range(joints):
        lower[j] = min(terms[LOWER, j] - POSITION_TOLERANCE, q[j])  # as JointLimits.allowed_range
        upper[j] = max(terms[UPPER, j] + POSITION_TOLERANCE, q[j])
    in_range = status == OK and stays_within(dt, values, b, accelerations, jerk, lower, upper)
    return status, worst, times, values, accelerations, dt, b, jerk, absolute, in_range, iterations
