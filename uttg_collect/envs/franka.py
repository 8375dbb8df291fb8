"""Franka Panda pick-and-lift scene (gym-hil's Panda + Robotiq 2F-85 with position servos), any output rate.

Action and observation layout (8,): ``joint1``..``joint7`` (rad, absolute; same joints and zero positions as
example-robot-data's ``panda_joint1..7``) and the gripper normalized 0 = closed .. 1 = open. The gripper is a
Robotiq 2F-85 (not the Franka hand): the value maps linearly to its ``fingers_actuator`` command,
``ctrl = 255 * (1 - g)`` (0 = fully open, 255 = fully closed, a position servo on the mean driver angle, 5 N
force limit); the observed gripper is ``1 - driver_angle / 0.8 rad``.

Reward 0–4: 1 a finger pad touches the cube; 2 both fingers hold it off the table; 3 it is held >= 5 cm above
its resting height; 4 it stayed there for ``hold_s`` (success).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from uttg_collect.envs.contacts import ContactSet
from uttg_collect.envs.franka_scene import (
    ARM_JOINTS,
    CUBE_HALF,
    GRIPPER_ACTUATOR,
    GRIPPER_CTRL_MAX,
    GRIPPER_TENDON,
    GRIPPER_TRAVEL,
    PAD_GEOMS,
    TABLE_TOP,
    ServoGains,
    build_franka_model,
)
from uttg_collect.envs.poses import uniform_position, validated_pose, yaw_quat
from uttg_collect.envs.rendering import RenderConfig
from uttg_collect.envs.sim_env import MujocoTaskEnv, Observation

ACTION_NAMES = (*ARM_JOINTS, "gripper")
#: the usual Panda ready pose (example-robot-data / libfranka), gripper open
HOME_ARM = (0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4)
CAMERAS = ("front", "wrist")
#: cube spawn area (m, world frame) and yaw range (rad)
CUBE_XY_LOW = (0.4, -0.15)
CUBE_XY_HIGH = (0.6, 0.15)
CUBE_YAW = np.pi / 4
CUBE_REST_Z = TABLE_TOP + CUBE_HALF


class FrankaEnv(MujocoTaskEnv):
    """Pick up the cube and hold it >= ``lift_height`` above the table for ``hold_s`` seconds."""

    def __init__(
        self,
        cameras: Sequence[str] | None = None,
        render: RenderConfig | None = None,
        reward_period: float = 0.02,
        lift_height: float = 0.05,
        hold_s: float = 0.5,
        gains: ServoGains | None = None,
    ) -> None:
        model = build_franka_model(gains)
        self.lift_height = float(lift_height)
        self.hold_s = float(hold_s)
        arm = [model.joint(name) for name in ARM_JOINTS]
        self._qpos_idx = np.array([model.jnt_qposadr[j.id] for j in arm])
        self._dof_idx = np.array([model.jnt_dofadr[j.id] for j in arm])
        self._arm_act = np.array([model.actuator(f"actuator{i}").id for i in range(1, 8)])
        self._grip_act = int(model.actuator(GRIPPER_ACTUATOR).id)
        self._tendon = int(model.tendon(GRIPPER_TENDON).id)
        self._lower = np.array([*(model.jnt_range[j.id][0] for j in arm), 0.0])
        self._upper = np.array([*(model.jnt_range[j.id][1] for j in arm), 1.0])
        self._cube_qpos = int(model.jnt_qposadr[model.joint("cube").id])
        self._cube_geom = int(model.geom("cube").id)
        self._table_geom = int(model.geom("table").id)
        pads = {name: int(model.geom(name).id) for name in PAD_GEOMS}
        self._left_pads = (pads["left_pad1"], pads["left_pad2"])
        self._right_pads = (pads["right_pad1"], pads["right_pad2"])
        self._lifted_since: float | None = None
        super().__init__(model, cameras=cameras, render=render, reward_period=reward_period)

    # ------------------------------------------------------------------ layout
    @property
    def action_names(self) -> tuple[str, ...]:
        return ACTION_NAMES

    @property
    def action_lower(self) -> np.ndarray:
        return self._lower.copy()

    @property
    def action_upper(self) -> np.ndarray:
        return self._upper.copy()

    @property
    def gripper_indices(self) -> tuple[int]:
        return (7,)

    @property
    def home_action(self) -> np.ndarray:
        return np.array([*HOME_ARM, 1.0])

    def _action_to_ctrl(self, action: np.ndarray) -> np.ndarray:
        ctrl = np.zeros(self.model.nu)
        ctrl[self._arm_act] = action[:7]
        ctrl[self._grip_act] = GRIPPER_CTRL_MAX * (1.0 - action[7])
        return ctrl

    def _robot_state(self) -> tuple[np.ndarray, np.ndarray]:
        grip = 1.0 - self.data.ten_length[self._tendon] / GRIPPER_TRAVEL
        grip_vel = -self.data.ten_velocity[self._tendon] / GRIPPER_TRAVEL
        qpos = np.append(self.data.qpos[self._qpos_idx], grip)
        qvel = np.append(self.data.qvel[self._dof_idx], grip_vel)
        return qpos, qvel

    # ------------------------------------------------------------------ episode
    def reset(
        self, seed: int | None = None, cube_pose: np.ndarray | Sequence[float] | None = None, render: bool = True
    ) -> Observation:
        """Start an episode with the cube at ``cube_pose`` (x, y, z[, qw, qx, qy, qz]) or drawn from ``seed``."""
        return self._reset(seed, {"cube_pose": cube_pose}, render)

    def _reset_scene(self, seed: int, poses: Mapping[str, Any]) -> dict[str, Any]:
        rng = np.random.RandomState(seed)
        xy = uniform_position(rng, list(CUBE_XY_LOW), list(CUBE_XY_HIGH))
        drawn = np.concatenate([xy, [CUBE_REST_Z], yaw_quat(rng.uniform(-CUBE_YAW, CUBE_YAW))])
        pose = drawn if poses.get("cube_pose") is None else validated_pose(poses["cube_pose"], "cube_pose")
        self.data.qpos[self._qpos_idx] = HOME_ARM
        self.data.qpos[self._cube_qpos : self._cube_qpos + 7] = pose
        self._lifted_since = None
        return {"task": "pick_cube", "seed": seed, "cube_pose": pose.copy()}

    def _compute_reward(self) -> float:
        contacts = ContactSet(self.model, self.data)
        left = contacts.any(self._cube_geom, self._left_pads)
        right = contacts.any(self._cube_geom, self._right_pads)
        on_table = contacts.touching(self._cube_geom, self._table_geom)
        height = self.data.qpos[self._cube_qpos + 2] - CUBE_REST_Z
        held = left and right and not on_table
        if held and height >= self.lift_height:
            if self._lifted_since is None:
                self._lifted_since = self.time
            return 4.0 if self.time - self._lifted_since >= self.hold_s - 1e-9 else 3.0
        self._lifted_since = None
        if held:
            return 2.0
        return 1.0 if left or right else 0.0

    def object_state(self) -> np.ndarray:
        return self.data.qpos[self._cube_qpos : self._cube_qpos + 7].copy()

    def cube_height(self) -> float:
        """Height of the cube's centre above its resting height on the table (m)."""
        return float(self.data.qpos[self._cube_qpos + 2] - CUBE_REST_Z)
