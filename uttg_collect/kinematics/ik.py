"""PlaCo differential IK for pose inputs: one or several end effectors solved in ONE QP per iteration.

Why differential (not global) IK: teleoperation streams are continuous, so warm-starting from the previous
solution and moving at most ``velocity limit x dt`` per sample gives continuous joint commands by
construction. An unreachable or singular target then yields the closest feasible configuration reachable
within this sample's step budget, and the residual says how far off it is; the state is never NaN.

Per sample: frame tasks (soft, one per end effector, the TCP offset folded into the target), a weak posture
task toward home for redundant arms (steers the null space; on 6-DoF arms it would only bias the pose, so it
is off there by default), a tiny regularization (damping near singularities), hard
joint limits, and per-iteration velocity limits with ``solver.dt = dt / iterations`` so the whole sample's
step obeys ``|Δq| <= v_max dt`` (then clipped once more, as a guarantee rather than a hope).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import placo

from uttg_collect.kinematics.errors import InvalidPoseError, RobotConfigError
from uttg_collect.kinematics.fk import ForwardKinematics
from uttg_collect.kinematics.pose import validate_poses
from uttg_collect.kinematics.robot_config import RobotConfig
from uttg_collect.kinematics.urdf_info import lock_joints

log = logging.getLogger(__name__)

__all__ = ["IkResult", "InvalidPoseError", "PoseIK"]

_TWO_SQRT2 = 2.0 * math.sqrt(2.0)


@dataclass(frozen=True)
class IkResult:
    """One IK sample: the solution and how well it reaches the targets (per end effector)."""

    q: np.ndarray  # (J,) URDF joint vector
    action: np.ndarray  # (A,) action vector (grippers as given or carried over)
    pos_err_m: np.ndarray  # (E,)
    rot_err_rad: np.ndarray  # (E,)
    iterations: int
    step_limited: bool  # some arm joint moved at its velocity limit this sample (target may be out of reach)

    @property
    def pos_err_mm(self) -> float:
        """Worst end effector's position error in mm."""
        return float(np.max(self.pos_err_m) * 1e3)

    @property
    def rot_err_deg(self) -> float:
        """Worst end effector's rotation error in degrees."""
        return float(np.degrees(np.max(self.rot_err_rad)))


class PoseIK:
    """Stateful IK: ``solve(targets)`` per input sample, warm-started from the previous solution.

    ``targets``: ``(E, 4, 4)`` TCP poses in ``robot.base_frame`` for ``robot.end_effectors`` in order
    (``(4, 4)`` accepted for one end effector).
    """

    def __init__(
        self,
        robot: RobotConfig,
        dt: float = 1.0 / 25.0,
        iterations: int = 4,
        position_weight: float = 1.0,
        orientation_weight: float = 0.5,
        posture_weight: float | None = None,
        regularization: float = 1e-6,
        step_tolerance: float = 1e-5,
        velocity_limits: bool = True,
    ) -> None:
        if dt <= 0 or iterations < 1:
            raise ValueError(f"dt must be > 0 and iterations >= 1, got dt={dt}, iterations={iterations}")
        self.robot = robot
        self.dt = float(dt)
        self.iterations = int(iterations)
        self.step_tolerance = step_tolerance
        self.velocity_limits = velocity_limits
        self.fk = ForwardKinematics(robot)
        self._world_T_base = self.fk.world_T_base
        self._tcp_inv = [np.linalg.inv(ee.tcp_offset) for ee in robot.end_effectors]
        self._limits = robot.joint_limits()
        self._gripper_idx = list(robot.gripper_indices)
        self._arm_action = list(robot.arm_indices)
        self._arm_joint = list(robot.arm_joint_indices)
        self._target_names = [f"target for end effector '{ee.name}'" for ee in robot.end_effectors]
        self._ee_frames = [ee.frame for ee in robot.end_effectors]
        self._tcp = np.stack([ee.tcp_offset for ee in robot.end_effectors])

        arm_joints = {robot.action[i].joint for i in robot.arm_indices}
        self._free = np.array([n in arm_joints for n in robot.joint_names])
        needed = {j for ee in robot.end_effectors for j in robot.urdf_info.supporting_joints(ee.frame)}
        locked = {n for n, free in zip(robot.joint_names, self._free) if not free and n not in needed}
        # fingers/passive joints that move no IK frame leave the model (masked DOFs still cost QP time)
        self._placo = placo.RobotWrapper("", placo.Flags.ignore_collisions, lock_joints(robot.kinematic_urdf(), locked))
        self._model_cols = np.array([k for k, n in enumerate(robot.joint_names) if n not in locked])
        self._idx = np.array([self._placo.get_joint_offset(robot.joint_names[k]) for k in self._model_cols])
        for k in self._model_cols:
            name = robot.joint_names[k]
            self._placo.set_joint_limits(name, float(self._limits.lower[k]), float(self._limits.upper[k]))
            self._placo.set_velocity_limit(name, float(self._limits.velocity[k]))
        self._solver = placo.KinematicsSolver(self._placo)
        self._solver.mask_fbase(True)
        self._solver.enable_joint_limits(True)
        self._solver.enable_velocity_limits(velocity_limits)
        self._solver.dt = self.dt / self.iterations
        for k in self._model_cols:
            if not self._free[k]:
                self._solver.mask_dof(robot.joint_names[k])  # a passive joint inside an EE chain: set, not solved
        self._q: np.ndarray = np.zeros(robot.num_joints)
        self._tasks = []
        for ee in robot.end_effectors:
            try:
                task = self._solver.add_frame_task(ee.frame, np.eye(4))
            except (RuntimeError, ValueError) as exc:
                raise RobotConfigError(
                    f"{robot.source_path}: end effector '{ee.name}': PlaCo cannot use frame "
                    f"'{ee.frame}' ({exc}); rename the URDF joint or link that shares its name"
                ) from exc
            task.configure(f"ee_{ee.name}", "soft", position_weight, orientation_weight)
            self._tasks.append(task)
        if posture_weight is None:  # only redundant arms have a null space to steer; elsewhere it only biases
            posture_weight = 1e-5 if any(len(ee.action_indices) > 6 for ee in robot.end_effectors) else 0.0
        if posture_weight > 0:
            posture = self._solver.add_joints_task()
            posture.configure("posture", "soft", posture_weight)
            posture.set_joints({robot.action[i].joint: float(robot.home_action[i]) for i in robot.arm_indices})
        self._solver.add_regularization_task(regularization)
        self._action = np.array(robot.home_action, dtype=float)
        self.reset()

    # ---- state ----------------------------------------------------------------------------------------
    @property
    def action(self) -> np.ndarray:
        """Current solution as an action vector ``(A,)`` (a copy)."""
        return self._action.copy()

    @property
    def q(self) -> np.ndarray:
        """Current solution as a URDF joint vector ``(J,)`` (a copy)."""
        return self._q.copy()

    def reset(self, action: np.ndarray | None = None) -> None:
        """Warm-start state := ``action`` (default: home). Out-of-range entries are clipped into the limits."""
        a = np.array(self.robot.home_action if action is None else action, dtype=float)
        if a.shape != (self.robot.action_dim,) or not np.all(np.isfinite(a)):
            raise ValueError(f"reset needs a finite ({self.robot.action_dim},) action, got {a.shape}")
        q = np.clip(self.robot.action_to_joints(a), self._limits.lower, self._limits.upper)
        self._set_q(q)
        self._action = self.robot.joints_to_action(q)
        self._action[self._gripper_idx] = a[self._gripper_idx]

    def _set_q(self, q: np.ndarray) -> None:
        self._q = np.array(q, dtype=float)
        full = self._placo.state.q  # a view on PlaCo's state
        full[self._idx] = self._q[self._model_cols]
        self._placo.state.q = full
        self._placo.update_kinematics()

    # ---- solving ----------------------------------------------------------------------------------------
    def check_targets(self, targets: np.ndarray) -> np.ndarray:
        """``targets`` as ``(E, 4, 4)``; ``InvalidPoseError`` (state untouched) if any pose is unusable."""
        arr = np.asarray(targets, dtype=float)
        n = len(self._tasks)
        if arr.shape == (4, 4) and n == 1:
            arr = arr[None]
        if arr.shape != (n, 4, 4):
            raise InvalidPoseError(
                f"targets: expected shape ({n}, 4, 4) for end effectors "
                f"{[e.name for e in self.robot.end_effectors]}, got {arr.shape}"
            )
        return validate_poses(arr, self._target_names)

    def solve(self, targets: np.ndarray, dt: float | None = None, gripper: np.ndarray | None = None) -> IkResult:
        """Move toward ``targets`` for one sample of length ``dt`` (default ``self.dt``).

        ``gripper``: normalized values, one per gripper in ``robot.grippers`` order; None keeps the previous.
        Raises ``InvalidPoseError`` for a bad target without changing the state.
        """
        arr = self.check_targets(targets)
        step_dt = self.dt if dt is None else float(dt)
        if not step_dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        action = self._action.copy()
        if gripper is not None:
            g = np.asarray(gripper, dtype=float).reshape(-1)
            if g.shape != (len(self.robot.grippers),) or not np.all(np.isfinite(g)):
                raise ValueError(f"gripper: expected {len(self.robot.grippers)} finite values, got {g}")
            action[self._gripper_idx] = np.clip(g, 0.0, 1.0)
        q_start = self._q.copy()
        if gripper is not None:
            q_start[~self._free] = self.robot.action_to_joints(action)[~self._free]
        np.clip(q_start, self._limits.lower, self._limits.upper, out=q_start)
        if not np.array_equal(q_start, self._q):  # PlaCo already holds self._q (the warm start)
            self._set_q(q_start)
        world_targets = self._world_T_base @ arr  # (E, 4, 4) TCP targets in the model's world frame
        for k, task in enumerate(self._tasks):
            task.T_world_frame = world_targets[k] @ self._tcp_inv[k]
        self._solver.dt = step_dt / self.iterations

        iterations = 0
        for iterations in range(1, self.iterations + 1):
            try:
                dq = self._solver.solve(True)
            except RuntimeError as exc:  # infeasible QP (should not happen: q starts inside its limits)
                log.warning("IK QP failed (%s); keeping the previous solution for this sample", exc)
                self._set_q(q_start)
                break
            self._placo.update_kinematics()
            if np.abs(dq).max() < self.step_tolerance:  # converged, or pinned by limits: more won't help
                break

        q = q_start.copy()
        q[self._model_cols] = self._placo.state.q[self._idx]
        if not np.isfinite(q).all():
            log.warning("IK produced a non-finite configuration; keeping the previous solution")
            q = q_start.copy()
        max_step = self._limits.velocity * step_dt
        delta = q - q_start
        abs_delta = np.abs(delta)
        step_limited = bool(np.any(abs_delta[self._free] >= 0.999 * max_step[self._free]))
        lo, hi = self._limits.lower, self._limits.upper
        if (abs_delta <= max_step).all() and (q >= lo).all() and (q <= hi).all():
            self._q = q  # the usual case: PlaCo's constraints held, its state is q
        else:  # guarantee, not hope: bound the step and the range, and tell PlaCo
            q = np.clip(q_start + np.clip(delta, -max_step, max_step), lo, hi)
        if q is not self._q:
            self._set_q(q)
        pos, rot = self._errors(world_targets)
        action[self._arm_action] = q[self._arm_joint]
        self._action = action
        return IkResult(q.copy(), action.copy(), pos, rot, iterations, step_limited)

    def _errors(self, world_targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per end effector: TCP position error (m) and rotation angle (rad), world frame.

        Scalar Python on purpose: for a handful of 4x4 poses it is faster than numpy's per-call overhead.
        The angle uses ||A - B||_F = 2 sqrt(2) sin(angle / 2), which is exact near 0 (acos of the trace is not).
        """
        targets = world_targets.tolist()
        pos = np.empty(len(self._tasks))
        rot = np.empty(len(self._tasks))
        for k, frame in enumerate(self._ee_frames):
            a = (self._placo.get_T_world_frame(frame) @ self._tcp[k]).tolist()
            t = targets[k]
            pos[k] = math.sqrt((a[0][3] - t[0][3]) ** 2 + (a[1][3] - t[1][3]) ** 2 + (a[2][3] - t[2][3]) ** 2)
            frob2 = 0.0
            for i in range(3):
                ai, ti = a[i], t[i]
                frob2 += (ai[0] - ti[0]) ** 2 + (ai[1] - ti[1]) ** 2 + (ai[2] - ti[2]) ** 2
            rot[k] = 2.0 * math.asin(min(1.0, math.sqrt(frob2) / _TWO_SQRT2))
        return pos, rot

    def forward(self, action: np.ndarray) -> np.ndarray:
        """TCP poses ``(E, 4, 4)`` (or ``(N, E, 4, 4)``) of an action vector, in the base frame."""
        return self.fk.from_action(action)
