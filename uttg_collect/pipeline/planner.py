"""The planning half of the command pipeline: IK for pose samples and the follower, behind one interface.

:class:`Planner` runs in this process (the simulated clock: deterministic, the result of a push is known at
once) and is what the wall clock's child process runs too (:mod:`planner_process`), so both clocks share one
definition of what a push does:

- a pose sample is solved by the same :class:`~uttg_collect.pipeline.input_stage.PoseSolver` (one IK step per
  sample, the first one settled);
- one bad sample (IK overflow, NaN, a target of the wrong length) is counted and reported ``invalid``; the
  stream goes on;
- when the robot's position is unknown (a real robot behind LeRobot), the follower starts at the first target;
- a failing re-plan lets the current plan finish at rest and starts a new follower there.

Results of pushes are ``PushResult`` tuples, read back with ``results()``; the pipeline records them.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uttg_collect.pipeline.input_stage import PoseSolver
from uttg_collect.trajectory.follower import Follower
from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.piecewise import GroupedPlan, end_time, evaluate_state

logger = logging.getLogger(__name__)

#: what one bad sample can raise inside IK or the follower; anything else is a bug and ends the episode
SAMPLE_ERRORS = (ValueError, ArithmeticError, np.linalg.LinAlgError)

#: ``(input row, push status, IK target or None, IK position error mm, rotation error deg, reject reason)``
PushResult = tuple[int, str, "np.ndarray | None", float, float, "str | None"]

State = tuple[np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class PlannerSpec:
    """Everything that defines a planner; picklable, so the wall clock's child process builds the same one."""

    method: str
    limits: JointLimits
    #: actuator groups planned on their own (``RobotConfig.actuator_groups``, any sequences; kept as tuples)
    groups: Sequence[Sequence[int]] | None
    rate_in: float
    rate_out: float
    #: robot name or parameter file whose IK solves pose samples (None: joint input only)
    ik_robot: str | None = None
    ik_posture_weight: float | None = None

    def __post_init__(self) -> None:
        if self.groups is not None:  # hashable and picklable, whatever the robot file gave
            object.__setattr__(self, "groups", tuple(tuple(int(j) for j in g) for g in self.groups))

    def new_follower(self) -> Follower:
        from uttg_collect.methods import make_follower

        return make_follower(self.method, self.limits, self.rate_in, self.rate_out, groups=self.groups)

    def new_solver(self) -> PoseSolver | None:
        if self.ik_robot is None:
            return None
        from uttg_collect.kinematics import load_robot
        from uttg_collect.kinematics.ik import PoseIK

        ik = PoseIK(load_robot(self.ik_robot), dt=1.0 / self.rate_in, posture_weight=self.ik_posture_weight)
        return PoseSolver(ik, 1.0 / self.rate_in)


class Planner:
    """Follower + IK in this process: ``start``, ``push``/``push_pose``, ``state``, ``results`` (see module doc)."""

    #: no plan board: in this process every tick has its command
    board = None
    error: str | None = None
    alive = True

    def __init__(self, spec: PlannerSpec) -> None:
        self.spec = spec
        self.solver = spec.new_solver()
        self.follower: Follower | None = None
        self.counters = {"sample_errors": 0, "plan_errors": 0}
        self._results: list[PushResult] = []
        self._finishing: tuple[GroupedPlan, float] | None = None  # (plan, rest time) after a failed re-plan
        self._last_q: np.ndarray = np.zeros(spec.limits.num_joints)
        spec.new_follower()  # a bad method spec fails here, before any episode

    def start(self, t0: float, q0: np.ndarray, wait_for_target: bool = False, epoch: float = 0.0) -> None:
        """A new episode at time ``t0`` from joints ``q0``; ``wait_for_target``: the robot's position is unknown
        (``q0`` only starts the IK), the follower starts at the first target. ``epoch``: unused (no wall clock
        here)."""
        q0 = np.asarray(q0, dtype=np.float64)
        if self.solver is not None:
            self.solver.reset(q0)
        self.follower = None
        if not wait_for_target:
            self.follower = self.spec.new_follower()
            self.follower.reset(t0, q0)
        self.counters = dict.fromkeys(self.counters, 0)
        self._results = []
        self._finishing, self._last_q = None, q0

    def push(self, row: int, stamp: float, target: np.ndarray, now: float) -> PushResult:
        return self._push(row, stamp, now, target=np.asarray(target, dtype=float))

    def push_pose(
        self, row: int, stamp: float, poses: np.ndarray, gripper: np.ndarray | None, now: float
    ) -> PushResult:
        return self._push(row, stamp, now, poses=poses, gripper=gripper)

    def _push(
        self,
        row: int,
        stamp: float,
        now: float,
        target: np.ndarray | None = None,
        poses: np.ndarray | None = None,
        gripper: np.ndarray | None = None,
    ) -> PushResult:
        pos_err, rot_err, reason, solved = float("nan"), float("nan"), None, None
        try:
            if target is None:
                if self.solver is None or poses is None:
                    raise ValueError("pose sample, but the planner has no IK for this robot")
                solved, pos_err, rot_err = self.solver.solve(poses, gripper, stamp)
                target = solved
            if self.follower is None:  # the robot's position is unknown: start where the operator is
                self.follower = self.spec.new_follower()
                self.follower.reset(now, target)
                status = "accepted"
            else:
                status = self.follower.push(stamp, target).value
        except SAMPLE_ERRORS as err:  # a bad pose (InvalidPoseError), target (InvalidTargetError), IK overflow
            self.counters["sample_errors"] += 1
            solved, status, reason = None, "invalid", f"{type(err).__name__}: {err}"
        result = (row, status, solved, float(pos_err), float(rot_err), reason)
        self._results.append(result)
        return result

    def results(self) -> list[PushResult]:
        out, self._results = self._results, []
        return out

    def state(self, t: float) -> State | None:
        """Position, velocity, acceleration at ``t`` (None before the first target when waiting for one)."""
        if self.follower is None:
            return None
        if self._finishing is not None:
            plan, rest_t = self._finishing
            if t < rest_t:
                return evaluate_state(plan, t, self.spec.limits.num_joints)
            self._finishing = None
        try:
            state = self.follower.state(t)
        except SAMPLE_ERRORS as err:
            rest_t = self.restart_at_rest(err, t, self._last_q)
            if self._finishing is not None and t < rest_t:
                return evaluate_state(self._finishing[0], t, self.spec.limits.num_joints)
            state = self.follower.state(t)  # a fresh follower at rest: a second failure is a bug, not a sample
        self._last_q = state[0]
        return state

    def restart_at_rest(self, err: BaseException, t: float, last_q: np.ndarray, dt: float = 0.0) -> float:
        """The follower failed at ``t``: its plan finishes at rest (``last_q`` without a plan), a new follower
        starts there; returns the time of that rest (on the ``dt`` grid when given)."""
        self.counters["plan_errors"] += 1
        logger.warning(
            "planner: re-plan failed (%s: %s); the command finishes its plan and restarts from rest",
            type(err).__name__,
            err,
        )
        assert self.follower is not None
        plan = self.follower.plan()
        rest_t = max(end_time(plan), t) if plan else t
        if dt:
            rest_t = float(np.ceil(rest_t / dt - 1e-9) * dt)
        rest_q = evaluate_state(plan, rest_t, self.spec.limits.num_joints)[0] if plan else last_q
        self._finishing = (plan, rest_t) if plan else None
        self.follower = self.spec.new_follower()
        self.follower.reset(rest_t, rest_q)
        return rest_t

    def tick(self, k: int, t: float) -> State | None:
        """The command of output tick ``k`` at time ``t``: computed now, in this process."""
        return self.state(t)

    def end(self) -> tuple[dict, list[PushResult]]:
        """The episode's counters and the results not read yet."""
        return self.summary(), self.results()

    def summary(self) -> dict:
        from uttg_collect.pipeline.episode import follower_summary

        return {**(follower_summary(self.follower) if self.follower is not None else {}), **self.counters}

    def close(self) -> None:
        """Nothing runs outside this process."""
