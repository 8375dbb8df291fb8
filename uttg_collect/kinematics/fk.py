"""Forward kinematics: action or joint vector → end-effector TCP poses in the robot's base frame.

Pure pinocchio (no PlaCo state), so it is safe to call from anywhere, e.g. to turn a leader arm's joints
into pose targets for a different follower.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from uttg_collect.kinematics.errors import RobotConfigError
from uttg_collect.kinematics.robot_config import RobotConfig


class ForwardKinematics:
    """TCP poses ``(E, 4, 4)`` of ``robot.end_effectors`` (in order) in ``robot.base_frame``."""

    def __init__(self, robot: RobotConfig) -> None:
        self.robot = robot
        self.model = pin.buildModelFromXML(robot.kinematic_urdf())
        self.data = self.model.createData()
        names = [self.model.names[i] for i in range(1, self.model.njoints)]
        if tuple(names) != robot.joint_names:
            raise RobotConfigError(f"{robot.source_path}: URDF joint order {names} differs from {robot.joint_names}")
        self._frame_ids = [self._frame_id(ee.frame) for ee in robot.end_effectors]
        self._tcp = np.stack([ee.tcp_offset for ee in robot.end_effectors])
        base_id = self._frame_id(robot.base_frame)
        if robot.urdf_info.supporting_joints(robot.base_frame):
            raise RobotConfigError(
                f"{robot.source_path}: key 'base_frame': '{robot.base_frame}' is moved by joints; "
                f"pose targets need a fixed base frame (use the URDF root link)"
            )
        pin.framesForwardKinematics(self.model, self.data, pin.neutral(self.model))
        self.world_T_base = self.data.oMf[base_id].homogeneous.copy()
        self.base_T_world = np.linalg.inv(self.world_T_base)

    def _frame_id(self, name: str) -> int:
        body = self.model.getFrameId(name, pin.FrameType.BODY)
        return body if body < self.model.nframes else self.model.getFrameId(name)

    @property
    def num_end_effectors(self) -> int:
        return len(self._frame_ids)

    def from_joints(self, q: np.ndarray) -> np.ndarray:
        """``(J,)`` → ``(E, 4, 4)``; ``(N, J)`` → ``(N, E, 4, 4)``."""
        q = np.asarray(q, dtype=float)
        if q.ndim == 2:
            return np.stack([self.from_joints(row) for row in q])
        if q.shape != (self.model.nq,):
            raise ValueError(f"joint vector has shape {q.shape}, expected ({self.model.nq},) in URDF order")
        pin.framesForwardKinematics(self.model, self.data, q)
        out = np.empty((len(self._frame_ids), 4, 4))
        for k, fid in enumerate(self._frame_ids):
            out[k] = self.base_T_world @ self.data.oMf[fid].homogeneous @ self._tcp[k]
        return out

    def from_action(self, action: np.ndarray) -> np.ndarray:
        """``(A,)`` → ``(E, 4, 4)``; ``(N, A)`` → ``(N, E, 4, 4)``."""
        return self.from_joints(self.robot.action_to_joints(action))
