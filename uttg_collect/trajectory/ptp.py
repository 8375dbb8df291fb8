"""Point-to-point start: a synchronized quintic from the robot's state to the first target at rest (spec §4).

Every joint uses the same duration, the shortest one at which all joints stay within their velocity,
acceleration and jerk limits, so the move is smooth and arrives together. Peaks and the duration search are
the compiled kernels of :mod:`uttg_collect.trajectory.compiled.quintic`.
"""

from __future__ import annotations

import numpy as np

from uttg_collect.trajectory.compiled import quintic
from uttg_collect.trajectory.compiled.arrays import c_floats
from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.piecewise import PiecewisePolynomial
from uttg_collect.trajectory.types import FloatArray


def rest_to_rest_duration(q0: FloatArray, qf: FloatArray, limits: JointLimits, min_duration: float = 0.0) -> float:
    """Minimal synchronized duration T* of the rest-to-rest quintic."""
    return float(
        quintic.rest_to_rest_duration(
            c_floats(q0), c_floats(qf), limits.velocity, limits.acceleration, limits.jerk, float(min_duration)
        )
    )


class QuinticTrajectory:
    """Synchronized quintic move; same ``state(t)`` interface as a plan, at rest after ``end_time``."""

    def __init__(
        self, start_time: float, q0: FloatArray, v0: FloatArray, a0: FloatArray, qf: FloatArray, duration: float
    ) -> None:
        self._set(
            start_time,
            qf,
            duration,
            quintic.coefficients(c_floats(q0), c_floats(v0), c_floats(a0), c_floats(qf), float(duration)),
        )

    def _set(self, start_time: float, qf: FloatArray, duration: float, coeffs: FloatArray) -> None:
        self.start_time = float(start_time)
        self.duration = float(duration)
        self.qf = c_floats(qf).copy()
        self.coeffs: FloatArray = coeffs
        self._range: tuple[FloatArray, FloatArray] | None = None
        self._ratio: tuple[JointLimits, float] | None = None  # (the limits it was computed for, ratio)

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
        if self._range is None:
            self._range = quintic.position_range(self.coeffs, self.duration)
        return self._range

    def jerk(self, t: float) -> FloatArray:
        x = min(max(t - self.start_time, 0.0), self.duration)
        if x >= self.duration or t < self.start_time:
            return np.zeros_like(self.qf)
        c = self.coeffs
        jerk: FloatArray = 6 * c[3] + x * (24 * c[4] + x * 60 * c[5])
        return jerk

    def max_ratio(self, limits: JointLimits) -> float:
        """Largest (peak / limit) over joints and derivatives (velocity, acceleration, jerk)."""
        if self._ratio is None or self._ratio[0] is not limits:
            ratio = quintic.max_ratio(self.coeffs, self.duration, limits.velocity, limits.acceleration, limits.jerk)
            self._ratio = (limits, float(ratio))
        return self._ratio[1]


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
    q0, qf = c_floats(q0), c_floats(qf)
    zeros = np.zeros_like(q0)
    v0 = zeros if v0 is None else c_floats(v0)
    a0 = zeros if a0 is None else c_floats(a0)
    duration, coeffs, ratio, lo, hi = quintic.plan_move(
        q0, v0, a0, qf, limits.velocity, limits.acceleration, limits.jerk, float(min_duration)
    )
    move = QuinticTrajectory.__new__(QuinticTrajectory)
    move._set(start_time, qf, duration, coeffs)
    move._range, move._ratio = (lo, hi), (limits, float(ratio))
    return move
