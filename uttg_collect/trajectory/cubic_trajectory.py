"""A piecewise cubic, C2 trajectory that starts at an absolute time and ends at rest (spec §2).

Piece k, local time ``tau = t - t_k``: ``q = s_k + b_k tau + m_k tau^2/2 + j_k tau^3/6``. Stored as
``(N, J)`` coefficient arrays; evaluated exactly (no resampling). Also gives the analytic per-piece peaks of
velocity, acceleration and jerk used by time scaling (§3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uttg_collect.trajectory.compiled.cubic import cubic_state
from uttg_collect.trajectory.piecewise import PiecewisePolynomial
from uttg_collect.trajectory.smoothing_spline import SplineSolution
from uttg_collect.trajectory.types import FloatArray

_PLUS_MINUS = np.array([[1.0], [-1.0]])


@dataclass(frozen=True)
class PiecePeaks:
    """Per piece ``(N, J)`` peak |velocity| (interior + end, excluding the start), |acceleration|, |jerk|."""

    velocity: FloatArray
    acceleration: FloatArray
    jerk: FloatArray


class CubicTrajectory:
    """Trajectory of one plan; ``state(t)`` is defined for every ``t`` (start state before, rest after)."""

    def __init__(self, start_time: float, solution: SplineSolution) -> None:
        s, m = solution.values, solution.accelerations
        intervals = solution.times[1:] - solution.times[:-1]
        dt = intervals[:, None]
        b = (s[1:] - s[:-1]) / dt - dt * (2.0 * m[:-1] + m[1:]) / 6.0
        self._set(start_time, solution.times, s, m, intervals, b, (m[1:] - m[:-1]) / dt)

    @classmethod
    def from_coefficients(
        cls,
        start_time: float,
        times: FloatArray,
        values: FloatArray,
        accelerations: FloatArray,
        intervals: FloatArray,
        b: FloatArray,
        jerk: FloatArray,
    ) -> CubicTrajectory:
        """A plan whose piece velocities ``b`` and jerks (``(N, J)``) are already known (the compiled
        planner computes them with the plan)."""
        trajectory = cls.__new__(cls)
        trajectory._set(start_time, times, values, accelerations, intervals, b, jerk)
        return trajectory

    def _set(
        self,
        start_time: float,
        times: FloatArray,
        values: FloatArray,
        accelerations: FloatArray,
        intervals: FloatArray,
        b: FloatArray,
        jerk: FloatArray,
    ) -> None:
        self.start_time = float(start_time)
        self.times, self.values, self.accelerations, self.intervals = times, values, accelerations, intervals
        self._b, self._j = b, jerk

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    @property
    def end_time(self) -> float:
        return self.start_time + self.duration

    @property
    def end_position(self) -> FloatArray:
        end: FloatArray = self.values[-1]
        return end

    @property
    def knot_velocities(self) -> FloatArray:
        """Velocity at each knot ``(N+1, J)`` (the last is the terminal velocity)."""
        k = len(self.intervals) - 1
        end = self._b[k] + self.accelerations[k] * self.intervals[k] + 0.5 * self._j[k] * self.intervals[k] ** 2
        return np.vstack([self._b, end])

    def _locate(self, t: float) -> tuple[int, float]:
        tau = t - self.start_time
        k = int(np.searchsorted(self.times, tau, side="right")) - 1
        k = min(max(k, 0), len(self.intervals) - 1)
        return k, tau - self.times[k]

    def state(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, velocity, acceleration at absolute time ``t``."""
        q, qd, qdd = cubic_state(self.times, self.values, self._b, self.accelerations, self._j, t - self.start_time)
        return q, qd, qdd

    def piecewise(self) -> PiecewisePolynomial:
        """The plan as plain coefficients (what the live servo evaluates when the planner falls behind)."""
        coeffs = np.stack([self.values[:-1], self._b, 0.5 * self.accelerations[:-1], self._j / 6.0], axis=1)
        return PiecewisePolynomial.from_pieces(
            self.start_time + self.times[:-1], self.start_time + self.times[1:], coeffs
        )

    def jerk(self, t: float) -> FloatArray:
        """Jerk at ``t`` (constant on each piece, zero outside the plan)."""
        tau = t - self.start_time
        if tau < 0.0 or tau >= self.times[-1]:
            return np.zeros_like(self.values[-1])
        jerk: FloatArray = self._j[self._locate(t)[0]].copy()
        return jerk

    def sample(self, times: FloatArray) -> FloatArray:
        """Positions ``(len(times), J)``: vectorized, for plots and tests."""
        tau = np.clip(np.asarray(times, dtype=float) - self.start_time, 0.0, self.times[-1])
        k = np.clip(np.searchsorted(self.times, tau, side="right") - 1, 0, len(self.intervals) - 1)
        x = (tau - self.times[k])[:, None]
        return self.values[k] + x * (self._b[k] + x * (0.5 * self.accelerations[k] + x * self._j[k] / 6.0))

    def position_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Cheap outer bounds of the position per joint (triangle inequality on each piece)."""
        dt = self.intervals[:, None]
        reach = np.abs(self._b) * dt + np.abs(self.accelerations[:-1]) * dt**2 / 2 + np.abs(self._j) * dt**3 / 6
        return (self.values[:-1] - reach).min(axis=0), (self.values[:-1] + reach).max(axis=0)

    def position_range(self) -> tuple[FloatArray, FloatArray]:
        """Exact minimum and maximum position per joint ``(J,)`` over the whole plan."""
        s, b, m, j = self.values[:-1], self._b, self.accelerations[:-1], self._j
        dt = self.intervals[:, None]
        lo = self.values.min(axis=0)
        hi = self.values.max(axis=0)
        # Velocity b + m tau + j tau^2 / 2 = 0 on each piece: up to two interior extrema.
        a2, a1, a0 = 0.5 * j, m, b
        with np.errstate(divide="ignore", invalid="ignore"):
            disc = np.sqrt(np.maximum(a1**2 - 4 * a2 * a0, 0.0))
            roots = [(-a1 + disc) / (2 * a2), (-a1 - disc) / (2 * a2), np.where(a1 != 0, -a0 / a1, np.nan)]
        for k, tau in enumerate(roots):
            if k == 2:
                tau = np.where(a2 == 0, tau, np.nan)
            ok = np.isfinite(tau) & (tau > 0) & (tau < dt)
            x = np.where(ok, tau, 0.0)
            value = s + x * (b + x * (0.5 * m + x * j / 6.0))
            lo = np.minimum(lo, np.where(ok, value, np.inf).min(axis=0))
            hi = np.maximum(hi, np.where(ok, value, -np.inf).max(axis=0))
        return lo, hi

    def stays_within(self, lower: FloatArray, upper: FloatArray) -> bool:
        """True if every position of the plan lies in ``[lower, upper]`` (per joint): the verdict of
        ``position_range`` against those bounds, at a fraction of the cost.

        Knot values are checked directly; the triangle-inequality bound of each piece then settles almost
        every (piece, joint) pair, and the interior extrema (at the roots of the velocity) are computed
        only for the pairs whose bound crosses a limit: in teleoperation, the few where a joint
        (typically a gripper) sits at its limit.
        """
        values = self.values
        if ((values < lower) | (values > upper)).any():
            return False
        s, b, m, j = values[:-1], self._b, self.accelerations[:-1], self._j
        dt = self.intervals[:, None]
        reach = np.abs(j) * (dt / 6.0)
        reach += 0.5 * np.abs(m)
        reach *= dt
        reach += np.abs(b)
        reach *= dt
        suspect = np.flatnonzero((s - reach < lower) | (s + reach > upper))
        if suspect.size == 0:
            return True
        num_joints = values.shape[1]
        joint = suspect % num_joints
        s, b, m, j = s.ravel()[suspect], b.ravel()[suspect], m.ravel()[suspect], j.ravel()[suspect]
        dt = self.intervals[suspect // num_joints]
        # Velocity b + m tau + j tau^2 / 2 = 0: up to two interior extrema per piece (as position_range).
        with np.errstate(divide="ignore", invalid="ignore"):
            disc = np.sqrt(np.maximum(m * m - 4 * (0.5 * j) * b, 0.0))
            tau = (_PLUS_MINUS * disc - m) / j
            linear = j == 0
            if linear.any():
                tau = np.concatenate([tau, np.where(linear & (m != 0), -b / m, np.nan)[None]])
        ok = (tau > 0) & (tau < dt)
        x = np.where(ok, tau, 0.0)
        value = s + x * (b + x * (0.5 * m + x * j / 6.0))
        return not (ok & ((value < lower[joint]) | (value > upper[joint]))).any()

    def peaks(self) -> PiecePeaks:
        """Analytic peaks on every piece; the velocity at a piece's start is excluded (it is inherited)."""
        b, m, j = self._b, self.accelerations[:-1], self._j
        dt = self.intervals[:, None]
        v_end = b + m * dt + 0.5 * j * dt**2
        velocity = np.abs(v_end)
        with np.errstate(divide="ignore", invalid="ignore"):
            tau_star = -m / j
            v_star = b - m**2 / (2.0 * j)
        inside = (j != 0) & (tau_star > 0) & (tau_star < dt)
        velocity = np.where(inside, np.maximum(velocity, np.abs(v_star)), velocity)
        acceleration = np.abs(self.accelerations[1:])
        return PiecePeaks(velocity=velocity, acceleration=acceleration, jerk=np.abs(j))
