"""Bimanual ALOHA (two ViperX 300 6DOF) from gym-aloha's MJCF, driven by plain ``mujoco`` at any output rate.

Same physics as gym-aloha 0.1.5 (its MJCF used in place, 2 ms step, Euler, same reset state and reward), but
no dm_control and no per-step rendering: physics-only stepping runs ~60x real time on one core.

Action and observation layout (14,), gym-aloha's: per arm (left, then right) waist, shoulder, elbow,
forearm_roll, wrist_angle, wrist_rotate (rad, absolute) and the gripper normalized 0 = closed .. 1 = open. The
gripper value maps linearly to the finger slide joints, 0 -> 0.01844 m, 1 -> 0.058 m, the two fingers mirrored
(+x, -x); MuJoCo then clamps the finger targets to their 0.021–0.057 m control range, as in gym-aloha.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np

from uttg_collect.envs.aloha_tasks import ALOHA_TASKS, AlohaTask
from uttg_collect.envs.assets import gym_aloha_asset
from uttg_collect.envs.errors import InvalidSceneError, SceneAssetError
from uttg_collect.envs.poses import validated_pose
from uttg_collect.envs.rendering import RenderConfig
from uttg_collect.envs.sim_env import MujocoTaskEnv, Observation

ARM_JOINTS = ("waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate")
SIDES = ("left", "right")
ACTION_NAMES = tuple(f"{side}_{joint}" for side in SIDES for joint in (*ARM_JOINTS, "gripper"))

#: finger slide position (m) at gripper 0 (closed) and 1 (open): gym-aloha's puppet gripper constants
FINGER_CLOSED = 0.01844
FINGER_OPEN = 0.058
FINGER_SPAN = FINGER_OPEN - FINGER_CLOSED
#: reset pose of each arm (rad) and finger (m): gym-aloha's START_ARM_POSE
HOME_ARM = (0.0, -0.96, 1.16, 0.0, -0.3, 0.0)
HOME_FINGER = 0.02239
CAMERAS = ("top", "angle", "left_wrist", "right_wrist")


def normalize_finger(position: np.ndarray | float) -> np.ndarray | float:
    """Finger slide position (m) -> normalized gripper (0 closed, 1 open)."""
    return (position - FINGER_CLOSED) / FINGER_SPAN


def unnormalize_finger(gripper: np.ndarray | float) -> np.ndarray | float:
    """Normalized gripper -> finger slide position (m)."""
    return gripper * FINGER_SPAN + FINGER_CLOSED


def load_aloha_model(task: AlohaTask) -> mujoco.MjModel:
    path = gym_aloha_asset(task.xml)
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as err:  # a mesh or include missing from the installed package
        raise SceneAssetError(f"cannot load {path.name} ({err}): reinstall with `uv pip install gym-aloha`") from err


class AlohaEnv(MujocoTaskEnv):
    """ALOHA transfer-cube or insertion scene with 14-D joint-position commands (see module doc)."""

    def __init__(
        self,
        task: str = "transfer_cube",
        cameras: Sequence[str] | None = None,
        render: RenderConfig | None = None,
        reward_period: float = 0.02,
    ) -> None:
        if task not in ALOHA_TASKS:
            raise InvalidSceneError(f"unknown ALOHA task {task!r}; choose one of {sorted(ALOHA_TASKS)}")
        self.task = ALOHA_TASKS[task]
        model = load_aloha_model(self.task)
        self._index_model(model)
        super().__init__(model, cameras=cameras, render=render, reward_period=reward_period)
        self._reward_fn = self.task.reward(model)

    def _index_model(self, model: mujoco.MjModel) -> None:
        arm_joints = [model.joint(f"vx300s_{side}/{j}") for side in SIDES for j in ARM_JOINTS]
        fingers = [model.joint(f"vx300s_{side}/left_finger") for side in SIDES]
        # action index -> (qpos address, dof address); gripper entries use the "left" finger slide
        joints = arm_joints[:6] + [fingers[0]] + arm_joints[6:] + [fingers[1]]
        self._qpos_idx = np.array([model.jnt_qposadr[j.id] for j in joints])
        self._dof_idx = np.array([model.jnt_dofadr[j.id] for j in joints])
        self._grip_idx = np.array([6, 13])
        lower = np.array([model.jnt_range[j.id][0] for j in joints])
        upper = np.array([model.jnt_range[j.id][1] for j in joints])
        lower[self._grip_idx], upper[self._grip_idx] = 0.0, 1.0
        self._lower, self._upper = lower, upper
        # ctrl = action[src] * scale + offset (16 actuators: 6 arm + 2 fingers per side, gym-aloha's order)
        src, scale, offset = [], [], []
        for arm in range(2):
            base = 7 * arm
            src += [base + i for i in range(6)] + [base + 6, base + 6]
            scale += [1.0] * 6 + [FINGER_SPAN, -FINGER_SPAN]
            offset += [0.0] * 6 + [FINGER_CLOSED, -FINGER_CLOSED]
        if model.nu != len(src):
            raise SceneAssetError(f"gym-aloha model has {model.nu} actuators, expected {len(src)}: unsupported version")
        self._ctrl_src, self._ctrl_scale, self._ctrl_offset = np.array(src), np.array(scale), np.array(offset)
        self._object_qpos = {
            key: int(model.jnt_qposadr[model.joint(joint).id]) for key, joint in self.task.objects.items()
        }
        self._home_qpos = np.array([*HOME_ARM, HOME_FINGER, -HOME_FINGER] * 2)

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
    def gripper_indices(self) -> tuple[int, int]:
        return (6, 13)

    @property
    def home_action(self) -> np.ndarray:
        grip = normalize_finger(HOME_FINGER)
        return np.array([*HOME_ARM, grip, *HOME_ARM, grip])

    def _action_to_ctrl(self, action: np.ndarray) -> np.ndarray:
        return action[self._ctrl_src] * self._ctrl_scale + self._ctrl_offset

    def _robot_state(self) -> tuple[np.ndarray, np.ndarray]:
        qpos = self.data.qpos[self._qpos_idx].copy()
        qvel = self.data.qvel[self._dof_idx].copy()
        qpos[self._grip_idx] = normalize_finger(qpos[self._grip_idx])
        qvel[self._grip_idx] = qvel[self._grip_idx] / FINGER_SPAN
        return qpos, qvel

    # ------------------------------------------------------------------ episode
    def reset(
        self,
        seed: int | None = None,
        cube_pose: np.ndarray | Sequence[float] | None = None,
        peg_pose: np.ndarray | Sequence[float] | None = None,
        socket_pose: np.ndarray | Sequence[float] | None = None,
        render: bool = True,
    ) -> Observation:
        """Start an episode; object poses are x, y, z[, qw, qx, qy, qz], drawn from ``seed`` when not given."""
        given = {"cube_pose": cube_pose, "peg_pose": peg_pose, "socket_pose": socket_pose}
        foreign = [key for key, value in given.items() if value is not None and key not in self.task.objects]
        if foreign:
            raise InvalidSceneError(
                f"{foreign} do not exist in the {self.task.name} task; it takes {list(self.task.objects)}"
            )
        return self._reset(seed, {key: given[key] for key in self.task.objects}, render)

    def _reset_scene(self, seed: int, poses: Mapping[str, Any]) -> dict[str, Any]:
        drawn = self.task.sample(np.random.RandomState(seed))
        scene: dict[str, Any] = {"task": self.task.name, "seed": seed}
        arm_qpos = self._home_qpos
        self.data.qpos[: len(arm_qpos)] = arm_qpos
        for key, adr in self._object_qpos.items():
            pose = drawn[key] if poses.get(key) is None else validated_pose(poses[key], key)
            self.data.qpos[adr : adr + 7] = pose
            scene[key] = pose.copy()
        return scene

    def _compute_reward(self) -> float:
        return float(self._reward_fn(self.model, self.data))

    def object_state(self) -> np.ndarray:
        return np.concatenate([self.data.qpos[adr : adr + 7] for adr in self._object_qpos.values()])
