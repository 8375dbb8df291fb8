"""The last stage before a command is sent: it never lets a step beyond the limits through.

Every command the servo sends passes here. A desired command whose finite differences against what was
really sent stay within the position, velocity, acceleration and jerk limits passes unchanged (that is every
tick of a UTTG plan). Otherwise the guard *acts*: it sends the next sample of a time-optimal jerk-limited
move (Ruckig) from the state actually sent toward the desired state, so whatever produced the jump (a planner
that fell behind, a method without limits, a bug) reaches the robot as a motion within the limits. It counts
every tick it acts.

Why this keeps the sampled stream within the limits: the commands sent are samples of one continuous curve,
the desired plan's pieces where the guard passes and Ruckig's moves where it acts, joined with equal position,
velocity and acceleration (the guard starts each move from the state it last sent). The velocity, acceleration
and jerk of that curve are bounded, and a finite difference of order n divided by dt**n is an average of the
n-th derivative over its window, so it is bounded too. Time passed in, no clock: the servo owns time.
"""

from __future__ import annotations

import numpy as np
import ruckig

from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.types import FloatArray

#: relative slack of the pass-through check (the plans are time-scaled to within 1e-6 of the limits)
REL_TOL = 1e-6
#: Ruckig needs finite limits; an "unlimited" joint gets one no motion reaches (as ``baselines.RuckigTracker``)
_UNLIMITED = 1e6


class OutputGuard:
    """``reset(q)`` at rest, then ``command(q, qd, qdd)`` once per output tick (``dt`` apart)."""

    def __init__(self, limits: JointLimits, dt: float) -> None:
        if not dt > 0:
            raise ValueError(f"output period must be > 0 s, got {dt}")
        self.limits, self.dt = limits, float(dt)
        n = limits.num_joints
        self._otg = ruckig.Ruckig(n)
        self._input = ruckig.InputParameter(n)
        # Ruckig plans against the limits themselves, so a plan running at a limit can be caught up with and
        # rejoined (its samples are within them exactly, see the module docstring).
        self._v_max = np.minimum(limits.velocity, _UNLIMITED)
        self._a_max = np.minimum(limits.acceleration, _UNLIMITED)
        self._input.max_velocity = self._v_max.tolist()
        self._input.max_acceleration = self._a_max.tolist()
        self._input.max_jerk = np.minimum(limits.jerk, _UNLIMITED).tolist()
        self.acted = 0
        self.reset(np.zeros(n))

    def reset(self, q: FloatArray) -> None:
        """The robot is at rest at ``q``."""
        q = np.asarray(q, dtype=float)
        self._sent = [q.copy(), q.copy(), q.copy()]  # last three positions sent, newest first
        self._state = (q.copy(), np.zeros_like(q), np.zeros_like(q))
        self.acted = 0

    @property
    def state(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, velocity, acceleration of the command last sent."""
        return self._state

    def command(self, q: FloatArray, qd: FloatArray | None = None, qdd: FloatArray | None = None) -> FloatArray:
        """The command to send this tick for the desired state; ``qd``/``qdd`` default to finite differences."""
        q = np.asarray(q, dtype=float)
        moving = qd is not None and qdd is not None
        if qd is None or qdd is None:  # a bare position: its own finite differences stand for the desired motion
            qd = (q - self._sent[0]) / self.dt
            qdd = (qd - (self._sent[0] - self._sent[1]) / self.dt) / self.dt
        if np.all(np.isfinite(q)) and self._passes(q):
            self._accept(q, np.asarray(qd, dtype=float), np.asarray(qdd, dtype=float))
            return q.copy()
        self.acted += 1
        target = np.where(np.isfinite(q), q, self._state[0])
        q_next, qd_next, qdd_next = self._move_toward(target, qd, qdd, moving)
        if not self._passes(q_next):  # the sent history was not on one smooth curve: clamp the differences
            q_next, qd_next, qdd_next = self._clamped(q_next)
        self._accept(q_next, qd_next, qdd_next)
        return q_next.copy()

    def _passes(self, q: FloatArray) -> bool:
        lim, dt, tol = self.limits, self.dt, 1.0 + REL_TOL
        q1, q2, q3 = self._sent
        if np.any(q < lim.lower - 1e-9) or np.any(q > lim.upper + 1e-9):
            return False
        v = (q - q1) / dt
        a = (q - 2 * q1 + q2) / dt**2
        j = (q - 3 * q1 + 3 * q2 - q3) / dt**3
        return bool(
            np.all(np.abs(v) <= lim.velocity * tol)
            and np.all(np.abs(a) <= lim.acceleration * tol)
            and np.all(np.abs(j) <= lim.jerk * tol)
        )

    def _move_toward(self, target: FloatArray, qd: FloatArray, qdd: FloatArray, moving: bool) -> tuple[FloatArray, ...]:
        """One tick of Ruckig's move from the sent state to ``target``: arriving with the desired velocity
        and acceleration when they are known (a plan's), else at rest."""
        lim = self.limits
        target = np.clip(target, lim.lower, lim.upper)
        q0, v0, a0 = self._state
        inp = self._input
        # Round-off residue on a state at rest makes Ruckig's solver fail (see baselines.RuckigTracker).
        inp.current_position = q0.tolist()
        inp.current_velocity = np.where(np.abs(v0) < 1e-9, 0.0, np.clip(v0, -self._v_max, self._v_max)).tolist()
        inp.current_acceleration = np.where(np.abs(a0) < 1e-9, 0.0, np.clip(a0, -self._a_max, self._a_max)).tolist()
        inp.target_position = target.tolist()
        moving = moving and bool(np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd)))
        for arrive_moving in (True, False) if moving else (False,):
            if arrive_moving:
                inp.target_velocity = np.clip(qd, -self._v_max, self._v_max).tolist()
                inp.target_acceleration = np.clip(qdd, -self._a_max, self._a_max).tolist()
            else:
                inp.target_velocity = [0.0] * len(target)
                inp.target_acceleration = [0.0] * len(target)
            trajectory = ruckig.Trajectory(len(target))
            try:
                result = self._otg.calculate(inp, trajectory)
            except (ruckig.RuckigError, RuntimeError):
                continue
            if result in (ruckig.Result.Working, ruckig.Result.Finished):
                q, qd_next, qdd_next = trajectory.at_time(min(self.dt, trajectory.duration))
                return (np.clip(np.asarray(q), lim.lower, lim.upper), np.asarray(qd_next), np.asarray(qdd_next))
        # No move could be planned (cannot happen from a state within the limits): brake in place.
        return self._brake()

    def _clamped(self, q: FloatArray) -> tuple[FloatArray, ...]:
        """The nearest step whose finite differences keep the limits; priority position, velocity,
        acceleration, then jerk (the only one that can still be exceeded, when the others force it)."""
        lim, dt = self.limits, self.dt
        q1, q2, q3 = self._sent
        v1, a1 = (q1 - q2) / dt, (q1 - 2 * q2 + q3) / dt**2
        a_wanted = ((q - q1) / dt - v1) / dt
        a = np.clip(a1 + dt * np.clip((a_wanted - a1) / dt, -lim.jerk, lim.jerk), -lim.acceleration, lim.acceleration)
        v = np.clip(v1 + dt * a, -lim.velocity, lim.velocity)
        q_next = np.clip(q1 + dt * v, lim.lower, lim.upper)
        v = (q_next - q1) / dt
        return q_next, v, (v - v1) / dt

    def _brake(self) -> tuple[FloatArray, ...]:
        q0, v0, a0 = self._state
        inp = ruckig.InputParameter(len(q0))
        inp.control_interface = ruckig.ControlInterface.Velocity
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = (
            self._input.max_velocity,
            self._input.max_acceleration,
            self._input.max_jerk,
        )
        inp.current_position, inp.current_velocity, inp.current_acceleration = q0.tolist(), v0.tolist(), a0.tolist()
        inp.target_velocity = [0.0] * len(q0)
        inp.target_acceleration = [0.0] * len(q0)
        trajectory = ruckig.Trajectory(len(q0))
        self._otg.calculate(inp, trajectory)
        q, qd, qdd = trajectory.at_time(min(self.dt, trajectory.duration))
        return np.clip(np.asarray(q), self.limits.lower, self.limits.upper), np.asarray(qd), np.asarray(qdd)

    def _accept(self, q: FloatArray, qd: FloatArray, qdd: FloatArray) -> None:
        self._sent = [q.copy(), self._sent[0], self._sent[1]]
        self._state = (q.copy(), qd.copy(), qdd.copy())
