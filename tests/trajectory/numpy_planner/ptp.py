"""Point-to-point start: a synchronized quintic from the robot's state to the first target at rest (spec §4).

Every joint uses the same duration, the shortest one at which all joints stay within their velocity,
acceleration and jerk limits, so the move is smooth and arrives together.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.piecewise import PiecewisePolynomial
from uttg_collect.trajectory.types import FloatArray

# Peak factors of the rest-to-rest quintic sigma(u) = 10u^3 - 15u^4 + 6u^5.
_VEL_PEAK = 15.0 / 8.0
_ACC_PEAK = 10.0 / np.sqrt(3.0)
_JERK_PEAK = 60.0
_DURATION_TOL = 1e-4


def rest_to_rest_duration(q0: FloatArray, qf: FloatArray, limits: JointLimits, min_duration: float = 0.0) -> float:
    """Minimal synchronized duration T* of the rest-to-rest quintic."""
    dist = np.abs(np.asarray(qf, dtype=float) - np.asarray(q0, dtype=float))
    t_vel = _VEL_PEAK * dist / limits.velocity
    t_acc = np.sqrt(_ACC_PEAK * dist / limits.acceleration)
    t_jerk = np.cbrt(_JERK_PEAK * dist / limits.jerk)
    return float(max(min_duration, np.max(np.concatenate([t_vel, t_acc, t_jerk]), initial=0.0)))


def _coefficients(q0: FloatArray, v0: FloatArray, a0: FloatArray, qf: FloatArray, duration: float) -> FloatArray:
    """``(6, J)`` coefficients c_0..c_5 of the quintic from (q0, v0, a0) to (qf, 0, 0) in ``duration``."""
    t = duration
    h = qf - q0
    return np.array(
        [
            q0,
            v0,
            a0 / 2.0,
            (20 * h - 12 * v0 * t - 3 * a0 * t**2) / (2 * t**3),
            (-30 * h + 16 * v0 * t + 3 * a0 * t**2) / (2 * t**4),
            (12 * h - 6 * v0 * t - a0 * t**2) / (2 * t**5),
        ]
    )


def _peak_abs(
    poly_coeffs: npt.NDArray[np.floating[Any]], derivative_coeffs: npt.NDArray[np.floating[Any]], duration: float
) -> float:
    """max |p(t)| on [0, T]: endpoints plus real roots of p' inside."""
    candidates = [0.0, duration]
    trimmed = np.trim_zeros(derivative_coeffs, "b")
    if trimmed.size > 1:
        roots = np.polynomial.polynomial.polyroots(trimmed)
        candidates += [r.real for r in roots if abs(r.imag) < 1e-9 and 0 < r.real < duration]
    return float(np.max(np.abs(np.polynomial.polynomial.polyval(np.array(candidates), poly_coeffs))))


class QuinticTrajectory:
    """Synchronized quintic move; same ``state(t)`` interface as a plan, at rest after ``end_time``."""

    def __init__(
        self, start_time: float, q0: FloatArray, v0: FloatArray, a0: FloatArray, qf: FloatArray, duration: float
    ) -> None:
        self.start_time = float(start_time)
        self.duration = float(duration)
        self.qf = np.asarray(qf, dtype=float).copy()
        self.coeffs = _coefficients(
            np.asarray(q0, float), np.asarray(v0, float), np.asarray(a0, float), self.qf, duration
        )

    @property
    def end_time(self) -> float:
        return self.start_time + self.duration

    @property
    def end_position(self) -> FloatArray:
        return self.qf

    def state(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        x = min(max(t - self.start_time, 0.0), self.duration)
        if x >= self.duration:
            zeros = np.zeros_like(self.qf)
            return self.qf.copy(), zeros, zeros.copy()
        c = self.coeffs
        q = c[0] + x * (c[1] + x * (c[2] + x * (c[3] + x * (c[4] + x * c[5]))))
        qd = c[1] + x * (2 * c[2] + x * (3 * c[3] + x * (4 * c[4] + x * 5 * c[5])))
        qdd = 2 * c[2] + x * (6 * c[3] + x * (12 * c[4] + x * 20 * c[5]))
        return q, qd, qdd

    def piecewise(self) -> PiecewisePolynomial:
        """The move as one piece of plain coefficients (see :mod:`uttg_collect.trajectory.piecewise`)."""
        return PiecewisePolynomial.from_pieces(
            np.array([self.start_time]), np.array([self.end_time]), self.coeffs[None]
        )

    def position_range(self) -> tuple[FloatArray, FloatArray]:
        """Exact minimum and maximum position per joint over the move."""
        lo, hi = np.empty(self.coeffs.shape[1]), np.empty(self.coeffs.shape[1])
        for j in range(self.coeffs.shape[1]):
            c = self.coeffs[:, j]
            d1 = np.trim_zeros(np.polynomial.polynomial.polyder(c), "b")
            candidates = [0.0, self.duration]
            if d1.size > 1:
                roots = np.polynomial.polynomial.polyroots(d1)
                candidates += [r.real for r in roots if abs(r.imag) < 1e-9 and 0 < r.real < self.duration]
            values = np.polynomial.polynomial.polyval(np.array(candidates), c)
            lo[j], hi[j] = values.min(), values.max()
        return lo, hi

    def jerk(self, t: float) -> FloatArray:
        x = min(max(t - self.start_time, 0.0), self.duration)
        if x >= self.duration or t < self.start_time:
            return np.zeros_like(self.qf)
        c = self.coeffs
        jerk: FloatArray = 6 * c[3] + x * (24 * c[4] + x * 60 * c[5])
        return jerk

    def max_ratio(self, limits: JointLimits) -> float:
        """Largest (peak / limit) over joints and derivatives (velocity, acceleration, jerk)."""
        ratio = 0.0
        for j in range(self.coeffs.shape[1]):
            c = self.coeffs[:, j]
            d1 = np.polynomial.polynomial.polyder(c, 1)
            d2 = np.polynomial.polynomial.polyder(c, 2)
            d3 = np.polynomial.polynomial.polyder(c, 3)
            d4 = np.polynomial.polynomial.polyder(c, 4)
            ratio = max(
                ratio,
                _peak_abs(d1, d2, self.duration) / limits.velocity[j],
                _peak_abs(d2, d3, self.duration) / limits.acceleration[j],
                _peak_abs(d3, d4, self.duration) / limits.jerk[j],
            )
        return ratio


def plan_ptp(
    start_time: float,
    q0: FloatArray,
    qf: FloatArray,
    limits: JointLimits,
    v0: FloatArray | None = None,
    a0: FloatArray | None = None,
    min_duration: float = 0.0,
) -> QuinticTrajectory:
    """Shortest feasible synchronized quintic from (q0, v0, a0) to (qf, 0, 0)."""
    q0 = np.asarray(q0, dtype=float)
    zeros = np.zeros_like(q0)
    v0 = zeros if v0 is None else np.asarray(v0, dtype=float)
    a0 = zeros if a0 is None else np.asarray(a0, dtype=float)
    t_lo = max(rest_to_rest_duration(q0, qf, limits, min_duration), 1e-3)
    if not (np.any(v0) or np.any(a0)):
        return QuinticTrajectory(start_time, q0, v0, a0, qf, t_lo)

    def feasible(duration: float) -> bool:
        return QuinticTrajectory(start_time, q0, v0, a0, qf, duration).max_ratio(limits) <= 1.0 + 1e-9

    # Feasibility is not monotone in T: scan a geometric grid, then bisect the first feasible bracket.
    previous, duration = None, t_lo
    for _ in range(60):
        if feasible(duration):
            break
        previous, duration = duration, duration * 1.25
    else:
        return QuinticTrajectory(start_time, q0, v0, a0, qf, duration)
    if previous is not None:
        lo, hi = previous, duration
        while hi - lo > _DURATION_TOL:
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
        duration = hi
    return QuinticTrajectory(start_time, q0, v0, a0, qf, duration)
