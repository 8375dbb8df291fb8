"""Evaluation metrics of a commanded stream (spec §7), pure numpy.

The commanded positions ``y`` ``(M, J)`` are sampled uniformly every ``dt`` seconds. Derivatives are finite
differences of what was actually sent, so impulsive baselines (hold, linear) are measured fairly; a first,
second or third difference divided by dt^k is a kernel-weighted average of the true derivative, so it
never exceeds a limit the continuous trajectory respects — the limit check needs no discretization slack.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.types import BoolArray, FloatArray


def mav(y: FloatArray, dt: float) -> float:
    """Mean absolute value of acceleration [rad/s^2] from second differences."""
    if len(y) < 3:
        return float("nan")
    return float(np.mean(np.abs(np.diff(y, n=2, axis=0))) / dt**2)


def jerk_rms(y: FloatArray, dt: float) -> float:
    """Root mean square of the third difference / dt^3 [rad/s^3]."""
    if len(y) < 4:
        return float("nan")
    return float(np.sqrt(np.mean((np.diff(y, n=3, axis=0) / dt**3) ** 2)))


def tracking_error_at_lag(
    out_t: FloatArray, out_q: FloatArray, ref_t: FloatArray, ref_q: FloatArray, lag: float
) -> FloatArray:
    """``|y(t_i + lag) - u_i|`` ``(len(ref_t), J)``, y linearly interpolated."""
    shifted = np.column_stack([np.interp(ref_t + lag, out_t, out_q[:, j]) for j in range(out_q.shape[1])])
    return np.abs(shifted - ref_q)


@dataclass(frozen=True)
class LatencyResult:
    latency: float  # [s]
    error: float  # mean |y(t + L) - u(t)| at L [rad]
    max_error: float  # max at L [rad]
    error_lag0: float  # mean error without lag compensation [rad]


def latency(
    out_t: FloatArray,
    out_q: FloatArray,
    ref_t: FloatArray,
    ref_q: FloatArray,
    max_lag: float = 0.5,
    step: float = 0.0005,
) -> LatencyResult:
    """Lag L in [0, max_lag] minimizing the mean |y(t+L) - u(t)|, on a grid refined by a parabola.

    ``ref_t`` should already be restricted to samples whose ``t + max_lag`` lies inside the output.
    """
    lags: FloatArray = np.arange(0.0, max_lag + 0.5 * step, step, dtype=float)
    errors = np.array([tracking_error_at_lag(out_t, out_q, ref_t, ref_q, float(lag)).mean() for lag in lags])
    best = refined_minimum(lags, errors, int(np.argmin(errors)), step)
    at_best = tracking_error_at_lag(out_t, out_q, ref_t, ref_q, float(best))
    return LatencyResult(
        latency=float(best), error=float(at_best.mean()), max_error=float(at_best.max()), error_lag0=float(errors[0])
    )


def refined_minimum(lags: FloatArray, errors: FloatArray, k: int, step: float) -> float:
    """The lag of the minimum ``errors[k]`` on the regular grid ``lags`` (spacing ``step``), refined by the
    parabola through it and its two neighbours (the grid point itself at an end or where the curve is flat)."""
    best = float(lags[k])
    if 0 < k < len(lags) - 1:
        e0, e1, e2 = errors[k - 1 : k + 2]
        denom = e0 - 2 * e1 + e2
        if denom > 0:
            best += float(0.5 * step * (e0 - e2) / denom)
    return best


def feasible_samples(ref_t: FloatArray, ref_q: FloatArray, velocity: FloatArray, acceleration: FloatArray) -> BoolArray:
    """``(len(ref_t),)`` bool: samples where the reference moves within ``velocity`` and ``acceleration`` on every joint.

    Why: a robot held to its limits must lag an operator who moves faster; that lag is the limit's, not the
    method's. Velocity and acceleration are the central first and second divided differences of the samples
    (exact for quadratics, non-uniform stamps allowed); the first and last sample have no stencil and count
    as infeasible.
    """
    t = np.asarray(ref_t, dtype=float)
    q = np.asarray(ref_q, dtype=float)
    ok = np.zeros(len(t), dtype=bool)
    if len(t) < 3:
        return ok
    h0 = (t[1:-1] - t[:-2])[:, None]
    h1 = (t[2:] - t[1:-1])[:, None]
    d0 = (q[1:-1] - q[:-2]) / h0
    d1 = (q[2:] - q[1:-1]) / h1
    vel = (d0 * h1 + d1 * h0) / (h0 + h1)  # the derivative of the parabola through the three samples
    acc = 2.0 * (d1 - d0) / (h0 + h1)
    ok[1:-1] = np.all(np.abs(vel) <= velocity, axis=1) & np.all(np.abs(acc) <= acceleration, axis=1)
    return ok


def masked_error(
    out_t: FloatArray, out_q: FloatArray, ref_t: FloatArray, ref_q: FloatArray, lag: float, mask: BoolArray
) -> float:
    """Mean ``|y(t_i + lag) - u_i|`` over the samples in ``mask`` (NaN when none is)."""
    if not np.any(mask):
        return float("nan")
    return float(tracking_error_at_lag(out_t, out_q, ref_t[mask], ref_q[mask], lag).mean())


def limit_violations(y: FloatArray, dt: float, limits: JointLimits, rel_tol: float = 1e-6) -> int:
    """Samples x joints where position, velocity, acceleration or jerk (finite differences) exceed the limits."""
    tol = 1.0 + rel_tol
    count = int(np.count_nonzero((y < limits.lower - 1e-9) | (y > limits.upper + 1e-9)))
    for order, bound in ((1, limits.velocity), (2, limits.acceleration), (3, limits.jerk)):
        if len(y) > order:
            derivative = np.abs(np.diff(y, n=order, axis=0)) / dt**order
            count += int(np.count_nonzero(derivative > bound * tol + 1e-9))
    return count


def nonfinite(y: FloatArray) -> int:
    return int(np.count_nonzero(~np.isfinite(y)))
