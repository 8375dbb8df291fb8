"""Per-joint kinematic limits shared by every trajectory method.

URDFs give position and velocity limits only; acceleration and jerk come from the robot's parameter file.
Arrays are plain ``(J,)`` float arrays in the robot's joint order (Ruckig's convention: limits as arrays).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from uttg_collect.errors import UttgError
from uttg_collect.trajectory.types import FloatArray, IntArray

POSITION_TOLERANCE = 1e-9  # rad: round-off allowance of the position-limit checks
# Rows of ``PlanningTerms.table``: the limits and their derived terms as one (10, J) array, the form the
# compiled planner (``trajectory/compiled``) takes them in.
LOWER, UPPER, VELOCITY, ACCELERATION, JERK = 0, 1, 2, 3, 4
INV_VELOCITY, INV_ACCELERATION, INV_JERK, BRAKE_INV_ACCELERATION, BRAKE_RAMP = 5, 6, 7, 8, 9


@dataclass(frozen=True)
class PlanningTerms:
    """Quantities of a ``JointLimits`` that every re-plan uses, computed once (the limits are immutable).

    Reciprocals turn per-plan divisions into multiplications (``1/inf = 0``: an unlimited joint never
    binds); the braking terms give ``|v|/a + a/j`` for the joints where it is finite and ``-inf`` elsewhere.
    """

    inv_velocity: FloatArray
    inv_acceleration: FloatArray
    inv_jerk: FloatArray
    brake_inv_acceleration: FloatArray
    brake_ramp: FloatArray
    finite_velocity_or_acceleration: bool
    finite_jerk: bool
    table: FloatArray  # (10, J), rows LOWER .. BRAKE_RAMP above


class LimitsError(UttgError, ValueError):
    """Limits that cannot be used for planning (wrong shape, non-positive, lower > upper)."""


@dataclass(frozen=True)
class JointLimits:
    """Position, velocity, acceleration and jerk limits, one entry per joint (SI units).

    ``velocity``/``acceleration``/``jerk`` are magnitudes (> 0, ``inf`` allowed = unlimited).
    """

    lower: FloatArray
    upper: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    jerk: FloatArray
    names: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        arrays = {}
        for key in ("lower", "upper", "velocity", "acceleration", "jerk"):
            value = np.atleast_1d(np.asarray(getattr(self, key), dtype=float)).copy()
            value.setflags(write=False)
            arrays[key] = value
            object.__setattr__(self, key, value)
        n = arrays["lower"].shape[0]
        for key, value in arrays.items():
            if value.shape != (n,):
                raise LimitsError(f"JointLimits.{key} has shape {value.shape}, expected ({n},) like 'lower'")
            if np.isnan(value).any():
                raise LimitsError(f"JointLimits.{key} contains NaN; give a number or inf for 'unlimited'")
        if np.any(arrays["lower"] > arrays["upper"]):
            bad = np.flatnonzero(arrays["lower"] > arrays["upper"]).tolist()
            raise LimitsError(f"JointLimits: lower > upper for joints {bad}; swap or fix the position limits")
        for key in ("velocity", "acceleration", "jerk"):
            if np.any(arrays[key] <= 0):
                bad = np.flatnonzero(arrays[key] <= 0).tolist()
                raise LimitsError(f"JointLimits.{key} must be > 0 (use inf for unlimited); bad joints {bad}")
        if self.names and len(self.names) != n:
            raise LimitsError(f"JointLimits.names has {len(self.names)} entries for {n} joints")
        object.__setattr__(self, "names", tuple(self.names))

    @cached_property
    def planning_terms(self) -> PlanningTerms:
        """Derived per-joint terms for the planner (cached on the instance)."""
        with np.errstate(invalid="ignore"):
            ramp = self.acceleration / self.jerk
        brakes = np.isfinite(ramp)
        table = np.stack(
            [
                self.lower,
                self.upper,
                self.velocity,
                self.acceleration,
                self.jerk,
                1.0 / self.velocity,
                1.0 / self.acceleration,
                1.0 / self.jerk,
                np.where(brakes, 1.0 / self.acceleration, 0.0),
                np.where(brakes, ramp, -np.inf),
            ]
        )
        table.setflags(write=False)
        return PlanningTerms(
            inv_velocity=table[INV_VELOCITY],
            inv_acceleration=table[INV_ACCELERATION],
            inv_jerk=table[INV_JERK],
            brake_inv_acceleration=table[BRAKE_INV_ACCELERATION],
            brake_ramp=table[BRAKE_RAMP],
            finite_velocity_or_acceleration=bool(
                np.isfinite(self.velocity).any() or np.isfinite(self.acceleration).any()
            ),
            finite_jerk=bool(np.isfinite(self.jerk).any()),
            table=table,
        )

    @property
    def num_joints(self) -> int:
        return int(self.lower.shape[0])

    @classmethod
    def unlimited(cls, num_joints: int) -> JointLimits:
        """No limits at all: useful for pure-math tests and as a neutral default."""
        inf = np.full(num_joints, np.inf)
        return cls(lower=-inf, upper=inf, velocity=inf, acceleration=inf, jerk=inf)

    def scaled(self, velocity: float = 1.0, acceleration: float = 1.0, jerk: float = 1.0) -> JointLimits:
        """Limits multiplied by the parameter file's ``max_*_factor`` values (UTTG's maxVel/Acc/JerkFactor)."""
        for name, factor in (("velocity", velocity), ("acceleration", acceleration), ("jerk", jerk)):
            if not factor > 0:
                raise LimitsError(f"{name} scale factor must be > 0, got {factor}")
        return JointLimits(
            lower=self.lower,
            upper=self.upper,
            velocity=self.velocity * velocity,
            acceleration=self.acceleration * acceleration,
            jerk=self.jerk * jerk,
            names=self.names,
        )

    def subset(self, indices: list[int] | IntArray) -> JointLimits:
        """Limits of a subset of joints, in the given order."""
        idx = np.asarray(indices, dtype=int)
        names = tuple(self.names[i] for i in idx) if self.names else ()
        return JointLimits(
            self.lower[idx], self.upper[idx], self.velocity[idx], self.acceleration[idx], self.jerk[idx], names
        )

    def clip_position(self, q: FloatArray) -> tuple[FloatArray, int]:
        """Clip ``q`` into ``[lower, upper]``; returns the clipped copy and how many joints were out of range."""
        clipped = np.clip(q, self.lower, self.upper)
        return clipped, int(np.count_nonzero(clipped != q))

    def contains_range(self, lo: FloatArray, hi: FloatArray, start: FloatArray | None = None) -> bool:
        """True if a motion spanning ``[lo, hi]`` per joint stays inside the position limits.

        A motion that starts outside (e.g. a robot parked beyond a tightened limit) may stay as far out as
        its start, but no further.
        """
        lower, upper = self.allowed_range(start)
        return bool(np.all(lo >= lower) and np.all(hi <= upper))

    def allowed_range(self, start: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
        """Per-joint bounds a motion from ``start`` may reach (the bounds ``contains_range`` checks against):
        the limits widened by ``POSITION_TOLERANCE``, and to ``start`` where it lies further out.

        The tolerance is not added on top of an out-of-range start: a plan may end 1e-9 out, and if each
        re-plan from there could go 1e-9 further, a joint re-planned every tick at its limit would creep out.
        """
        lower, upper = self.lower - POSITION_TOLERANCE, self.upper + POSITION_TOLERANCE
        if start is not None:
            lower, upper = np.minimum(lower, start), np.maximum(upper, start)
        return lower, upper
