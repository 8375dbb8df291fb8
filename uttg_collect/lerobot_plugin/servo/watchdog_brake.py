"""The servo's watchdog: when ``send_action`` stops, stop the robot as fast as the limits allow, and hold.

Why not just let the plan run out: the generator ends every plan at rest, but after the last action a plan
may still travel for a while (measured: 0.76 s to rest after the last action of a 0.5 Hz sine, mode fast).
A policy or teleoperator that stopped sending is not asking for that motion. So once
the pipeline's watchdog reports a stall (no accepted action for ``watchdog_s``), the servo sends a
time-optimal jerk-limited stop (Ruckig, velocity interface, target velocity 0) from the state last sent,
joined with equal position, velocity and acceleration, then holds the rest position. A stop whose path
would leave the position range is not taken: the plan, which stays inside by construction, runs to its end
instead. When actions come back after the stop, the pipeline starts again from the rest position (the
action that ended the stall only restarts it; the following ones are planned from rest).
"""

from __future__ import annotations

import logging

import numpy as np
import ruckig

from uttg_collect.trajectory.limits import JointLimits

logger = logging.getLogger(__name__)

#: Ruckig needs finite limits: an "unlimited" joint gets one that no motion reaches
_UNLIMITED = 1e6


class WatchdogBrake:
    """``update(t, q, state, stalled)`` once per tick: the command to send (see module docstring)."""

    def __init__(self, limits: JointLimits, lower: np.ndarray, upper: np.ndarray) -> None:
        self.lower, self.upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        n = limits.num_joints
        self._input = ruckig.InputParameter(n)
        self._input.control_interface = ruckig.ControlInterface.Velocity
        self._input.max_velocity = np.minimum(limits.velocity, _UNLIMITED).tolist()
        self._input.max_acceleration = np.minimum(limits.acceleration, _UNLIMITED).tolist()
        self._input.max_jerk = np.minimum(limits.jerk, _UNLIMITED).tolist()
        self._input.target_velocity = [0.0] * n
        self._input.target_acceleration = [0.0] * n
        self._trajectory: ruckig.Trajectory | None = None
        self._t0 = 0.0
        self._declined = False  # this stall's stop would leave the range: the plan runs out instead
        self.stops = 0

    @property
    def active(self) -> bool:
        return self._trajectory is not None

    def _plan_stop(self, t: float, state: tuple[np.ndarray, np.ndarray, np.ndarray]) -> bool:
        q, qd, qdd = (np.asarray(x, dtype=float) for x in state)
        inp = self._input
        inp.current_position = q.tolist()
        inp.current_velocity = np.where(np.abs(qd) < 1e-9, 0.0, qd).tolist()
        inp.current_acceleration = np.where(np.abs(qdd) < 1e-9, 0.0, qdd).tolist()
        trajectory = ruckig.Trajectory(len(q))
        try:
            result = ruckig.Ruckig(len(q)).calculate(inp, trajectory)
        except (ruckig.RuckigError, RuntimeError):
            return False
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            return False
        extrema = trajectory.position_extrema
        lowest = np.array([e.min for e in extrema])
        highest = np.array([e.max for e in extrema])
        if np.any(lowest < self.lower - 1e-9) or np.any(highest > self.upper + 1e-9):
            return False
        self._trajectory, self._t0 = trajectory, t
        self.stops += 1
        logger.warning(
            "uttg_servo: no action for the watchdog's time: stopping within the limits in %.3f s, then holding",
            trajectory.duration,
        )
        return True

    def cancel(self) -> None:
        """The pipeline starts again from the robot's own position (a scene reset): no stop in progress."""
        self._trajectory, self._declined = None, False

    def at_rest(self, t: float) -> bool:
        return self._trajectory is not None and t - self._t0 >= self._trajectory.duration

    def position(self, t: float) -> np.ndarray:
        assert self._trajectory is not None
        q, _, _ = self._trajectory.at_time(min(max(0.0, t - self._t0), self._trajectory.duration))
        return np.clip(np.asarray(q), self.lower, self.upper)

    def update(
        self, t: float, q: np.ndarray, state: tuple[np.ndarray, np.ndarray, np.ndarray], stalled: bool
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """``(command to send, rest position to restart the pipeline from or None)``; ``q`` is the
        pipeline's command of this tick and ``state`` its (position, velocity, acceleration)."""
        if not stalled:
            self._declined = False
        if self._trajectory is None:
            if stalled and not self._declined and not self._plan_stop(t, state):
                self._declined = True
            return (q if self._trajectory is None else self.position(t)), None
        command = self.position(t)
        if not stalled and self.at_rest(t):
            self._trajectory = None
            logger.info("uttg_servo: actions resumed; planning from the rest position")
            return command, command
        return command, None
