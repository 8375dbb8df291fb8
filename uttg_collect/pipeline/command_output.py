"""What the servo sends, on either clock: the desired command through the output guard, into the robot's range.

- the desired command comes from the follower (sim clock), the planner's ring, or — when the planner fell behind
  (wall clock) — the published plan, evaluated here (:mod:`plan_board`): an underrun continues the plan toward
  its rest, it never holds and jumps;
- :class:`~uttg_collect.trajectory.output_guard.OutputGuard` keeps every step within the velocity, acceleration
  and jerk limits of the planner (the last line of defence; it counts the ticks it acts on);
- the result is clipped into the robot's own position range: grippers are planned with a margin beyond 0..1
  (see ``rig.planning_limits``) and sent, stored and recorded inside 0..1.
"""

from __future__ import annotations

import numpy as np

from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.output_guard import OutputGuard
from uttg_collect.trajectory.piecewise import evaluate_state


class CommandOutput:
    """``reset(q)`` at rest (None: unknown, the first command sent sets it), then ``send(...)``,
    ``continue_plan(board, t)`` or ``hold()`` once per tick."""

    def __init__(self, planning_limits: JointLimits, robot_limits: JointLimits, dt: float) -> None:
        self.guard = OutputGuard(planning_limits, dt)
        self.lower, self.upper = robot_limits.lower, robot_limits.upper
        self.num_joints = planning_limits.num_joints
        self.reset(None)

    def reset(self, q: np.ndarray | None) -> None:
        self._known = q is not None
        if q is not None:
            self.guard.reset(q)
        self.underruns = 0  # ticks the planner had not computed in time
        self.plan_ticks = 0  # of those, ticks sent from the published plan
        self.startup_ticks = 0  # ticks before the planner's first command: the robot rests where it was reset
        self._plan = None
        self._started = self._in_underrun = False

    @property
    def started(self) -> bool:
        """The robot's position is known (reset with one, or a first command was sent)."""
        return self._known

    def send(self, q: np.ndarray, qd: np.ndarray | None = None, qdd: np.ndarray | None = None) -> np.ndarray:
        """The command to send for the desired state (``qd``/``qdd`` when known, as a plan gives them)."""
        if not self._known:  # the first command of a robot whose position was unknown: it starts there
            self.guard.reset(q)
            self._known = True
        self._started, self._in_underrun = True, False
        return self._emit(q, qd, qdd)

    def hold(self) -> np.ndarray:
        """No desired state this tick: stay where the last command was, brought to rest."""
        q = self.guard.state[0]
        return self._emit(q, np.zeros_like(q), np.zeros_like(q))

    def continue_plan(self, board, t: float) -> np.ndarray:
        """An underrun at ``t``: continue the published plan (see :mod:`plan_board` for which one)."""
        plan = board.plan_at(t, first_underrun_tick=not self._in_underrun)
        if plan is not None:
            self._plan = plan
        if self._plan is None and not self._started:  # the planner has not begun: rest where reset
            self.startup_ticks += 1
            return np.clip(self.guard.state[0], self.lower, self.upper)
        self.underruns += 1
        self._in_underrun = True
        if self._plan is None:  # nothing readable: stay where the last command was, brought to rest
            return self.hold()
        self.plan_ticks += 1
        return self._emit(*evaluate_state(self._plan, t, self.num_joints))

    def _emit(self, q: np.ndarray, qd: np.ndarray | None, qdd: np.ndarray | None) -> np.ndarray:
        return self.clip(self.guard.command(q, qd, qdd))

    def clip(self, q: np.ndarray) -> np.ndarray:
        """Into the robot's own position range."""
        return np.clip(q, self.lower, self.upper)

    @property
    def guard_acted(self) -> int:
        return self.guard.acted

    def counters(self) -> dict[str, int]:
        return {
            "command_underruns": self.underruns,
            "underrun_plan_ticks": self.plan_ticks,
            "guard_acted": self.guard_acted,
            "startup_ticks": self.startup_ticks,
        }
