"""Baselines behind the same :class:`Follower` interface, for side-by-side benchmarks.

- ``ZeroOrderHold``: send the newest input until the next one (what LeRobot does today).
- ``LinearInterpolation``: causal — ramp from the current command to the newest input over one input
  period, so the output is one period behind and continuous, but its acceleration is impulsive.
- ``RuckigTracker``: the ``ruckig`` package re-planning a time-optimal jerk-limited move to the newest input
  (at rest) under the same limits, as MoveIt's Ruckig smoothing plugin does.
"""

from __future__ import annotations

import numpy as np
import ruckig

from uttg_collect.trajectory.follower import Follower, State
from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.types import FloatArray

# Ruckig needs finite limits; "unlimited" joints get a value no human motion reaches.
_UNLIMITED = 1e6


class ZeroOrderHold(Follower):
    def _reset(self, t: float, q: FloatArray) -> None:
        self._q = q

    def _push(self, t: float, q: FloatArray) -> None:
        self._q = q

    def _state(self, t: float) -> State:
        zeros = np.zeros_like(self._q)
        return self._q.copy(), zeros, zeros.copy()


class LinearInterpolation(Follower):
    def __init__(self, limits: JointLimits, input_period: float) -> None:
        super().__init__(limits)
        self.input_period = float(input_period)

    def _reset(self, t: float, q: FloatArray) -> None:
        self._from = q
        self._to = q
        self._start = t
        self._pending = False

    def _push(self, t: float, q: FloatArray) -> None:
        self._to_next = q
        self._pending = True

    def _state(self, t: float) -> State:
        if self._pending:  # the new input takes effect at the first output time after it arrived
            self._from = self._position(t)
            self._to = self._to_next
            self._start = t
            self._pending = False
        u = (t - self._start) / self.input_period
        if u >= 1.0:
            zeros = np.zeros_like(self._to)
            return self._to.copy(), zeros, zeros.copy()
        velocity = (self._to - self._from) / self.input_period
        return self._position(t), velocity, np.zeros_like(velocity)

    def _position(self, t: float) -> FloatArray:
        u = min(max((t - self._start) / self.input_period, 0.0), 1.0)
        return self._from + u * (self._to - self._from)


class RuckigTracker(Follower):
    def __init__(self, limits: JointLimits) -> None:
        super().__init__(limits)
        n = limits.num_joints
        self._otg = ruckig.Ruckig(n)
        self._input = ruckig.InputParameter(n)
        self._input.max_velocity = np.minimum(limits.velocity, _UNLIMITED).tolist()
        self._input.max_acceleration = np.minimum(limits.acceleration, _UNLIMITED).tolist()
        self._input.max_jerk = np.minimum(limits.jerk, _UNLIMITED).tolist()
        self._trajectory = ruckig.Trajectory(n)
        self.failures = 0  # calculations Ruckig refused

    def _reset(self, t: float, q: FloatArray) -> None:
        self._rest = q
        self._start: float | None = None
        self._target: FloatArray | None = None

    def _push(self, t: float, q: FloatArray) -> None:
        self._target = q

    def _state(self, t: float) -> State:
        if self._target is not None:
            q, qd, qdd = self._current(t)
            # Round-off residue (1e-17 rad/s) on a trajectory's end state can make Ruckig's solver fail.
            qd, qdd = np.where(np.abs(qd) < 1e-9, 0.0, qd), np.where(np.abs(qdd) < 1e-9, 0.0, qdd)
            inp = self._input
            inp.current_position, inp.current_velocity, inp.current_acceleration = q.tolist(), qd.tolist(), qdd.tolist()
            inp.target_position = self._target.tolist()
            inp.target_velocity = [0.0] * len(q)
            inp.target_acceleration = [0.0] * len(q)
            trajectory = ruckig.Trajectory(self.num_joints)
            try:
                result = self._otg.calculate(inp, trajectory)
            except ruckig.RuckigError:
                result = None
            if result in (ruckig.Result.Working, ruckig.Result.Finished):
                self._trajectory, self._start = trajectory, t
            else:  # keep following the previous trajectory (it ends at rest)
                self.failures += 1
            self._target = None
        return self._current(t)

    def _current(self, t: float) -> State:
        if self._start is None:
            zeros = np.zeros_like(self._rest)
            return self._rest.copy(), zeros, zeros.copy()
        q, qd, qdd = self._trajectory.at_time(min(t - self._start, self._trajectory.duration))
        return np.asarray(q), np.asarray(qd), np.asarray(qdd)
