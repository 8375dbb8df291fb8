"""Scripted motions for the env tests: joint waypoints from object poses (damped least-squares IK on the
MuJoCo model itself), played back as smooth joint commands at a chosen output rate."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from uttg_collect.envs.sim_env import EpisodeStatus, MujocoTaskEnv


def solve_ik(
    model: mujoco.MjModel,
    q_init: np.ndarray,
    body: str,
    offset: np.ndarray,
    target_pos: np.ndarray,
    target_rot: np.ndarray,
    qpos_idx: np.ndarray,
    iters: int = 300,
    damping: float = 1e-3,
    max_step: float = 0.1,
) -> np.ndarray:
    """Joint values (at ``qpos_idx``) placing point ``offset`` of ``body`` at ``target_pos`` with ``target_rot``."""
    data = mujoco.MjData(model)
    data.qpos[:] = q_init
    bid = model.body(body).id
    dof_idx = np.array([model.jnt_dofadr[np.flatnonzero(model.jnt_qposadr == i)[0]] for i in qpos_idx])
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    lower = model.jnt_range[[np.flatnonzero(model.jnt_qposadr == i)[0] for i in qpos_idx], 0]
    upper = model.jnt_range[[np.flatnonzero(model.jnt_qposadr == i)[0] for i in qpos_idx], 1]
    for _ in range(iters):
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        rot = data.xmat[bid].reshape(3, 3)
        point = data.xpos[bid] + rot @ offset
        err_p = target_pos - point
        err_r_mat = target_rot @ rot.T
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, err_r_mat.ravel())
        err_r = np.zeros(3)
        mujoco.mju_quat2Vel(err_r, quat, 1.0)
        if np.linalg.norm(err_p) < 1e-5 and np.linalg.norm(err_r) < 1e-4:
            break
        mujoco.mj_jac(model, data, jacp, jacr, point, bid)
        jac = np.vstack([jacp[:, dof_idx], jacr[:, dof_idx]])
        err = np.concatenate([err_p, err_r])
        dq = jac.T @ np.linalg.solve(jac @ jac.T + damping * np.eye(6), err)
        dq *= min(1.0, max_step / max(np.abs(dq).max(), 1e-12))
        data.qpos[qpos_idx] = np.clip(data.qpos[qpos_idx] + dq, lower, upper)
    return data.qpos[qpos_idx].copy()


@dataclass
class Waypoint:
    """Reach ``q`` (action layout) ``duration`` seconds after the previous waypoint (min-jerk blend)."""

    q: np.ndarray
    duration: float


def min_jerk_path(start: np.ndarray, waypoints: Sequence[Waypoint]) -> Callable[[float], np.ndarray]:
    """Command as a function of time through the waypoints, holding the last one."""
    knots = [(0.0, np.asarray(start, dtype=float))]
    for wp in waypoints:
        knots.append((knots[-1][0] + wp.duration, np.asarray(wp.q, dtype=float)))

    def command(t: float) -> np.ndarray:
        for (t0, q0), (t1, q1) in zip(knots[:-1], knots[1:], strict=True):
            if t < t1:
                s = (t - t0) / (t1 - t0)
                s = s**3 * (10 - 15 * s + 6 * s**2)
                return q0 + s * (q1 - q0)
        return knots[-1][1].copy()

    return command


def drive(env: MujocoTaskEnv, command: Callable[[float], np.ndarray], duration: float, rate: float) -> EpisodeStatus:
    """Send ``command(t_k)`` at every output tick ``t_k = k / rate`` until ``duration``."""
    status = env.status()
    for k in range(int(round(duration * rate))):
        status = env.step_until((k + 1) / rate, command(k / rate))
        if status.done:
            break
    return status


def rot_from_axes(x: Sequence[float], y: Sequence[float]) -> np.ndarray:
    """Rotation matrix with columns x, y, x × y (x, y orthonormal)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    return np.column_stack([x, y, np.cross(x, y)])


# ---------------------------------------------------------------------------------------------- ALOHA transfer
ALOHA_GRASP_OFFSET = np.array([0.10, 0.0, 0.0])  # between the fingertips, in the gripper_link frame
ALOHA_ARM = {
    "right": ("vx300s_right/gripper_link", np.arange(8, 14)),
    "left": ("vx300s_left/gripper_link", np.arange(0, 6)),
}
ALOHA_MEET = np.array([0.0, 0.5, 0.25])


def _aloha_ik(env: MujocoTaskEnv, arm: str, pos: np.ndarray, rot: np.ndarray, qpos: np.ndarray) -> np.ndarray:
    """IK for one arm; of the two finger orientations (y, -y) take the one with the least wrist roll."""
    body, idx = ALOHA_ARM[arm]
    flipped = rot.copy()
    flipped[:, 1:] *= -1
    solutions = [solve_ik(env.model, qpos, body, ALOHA_GRASP_OFFSET, pos, r, idx) for r in (rot, flipped)]
    q = min(solutions, key=lambda s: abs(s[3]) + abs(s[5]))
    qpos[idx] = q
    return q


def _aloha_action(left: np.ndarray, left_grip: float, right: np.ndarray, right_grip: float) -> np.ndarray:
    return np.concatenate([left, [left_grip], right, [right_grip]])


def aloha_transfer(env: MujocoTaskEnv, believed_cube: Sequence[float], rate: float) -> EpisodeStatus:
    """Right arm picks the cube where it is believed to be and brings it to mid-air; the left arm then grasps
    the cube where it actually is (or the meeting point when the cube is not up)."""
    cube = np.array(believed_cube[:3], dtype=float)
    cube[2] = 0.02  # resting on the table
    tilt = np.deg2rad(60.0)
    pick = rot_from_axes([-np.cos(tilt), 0.0, -np.sin(tilt)], [0.0, 1.0, 0.0])
    toward_left = rot_from_axes([-1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    toward_right = rot_from_axes([1.0, 0.0, 0.0], [0.0, 0.0, 1.0])  # fingers vertical: clear of the right ones
    qpos = env.data.qpos.copy()
    r_pre = _aloha_ik(env, "right", cube + [0.0, 0.0, 0.08], pick, qpos)
    r_grasp = _aloha_ik(env, "right", cube, pick, qpos)
    r_meet = _aloha_ik(env, "right", ALOHA_MEET + [0.02, 0.0, 0.0], toward_left, qpos)
    left_home = env.home_action[:6]
    stage1 = [
        Waypoint(_aloha_action(left_home, 1, r_pre, 1), 1.0),
        Waypoint(_aloha_action(left_home, 1, r_grasp, 1), 0.6),
        Waypoint(_aloha_action(left_home, 1, r_grasp, 0), 0.4),
        Waypoint(_aloha_action(left_home, 1, r_grasp, 0), 0.2),
        Waypoint(_aloha_action(left_home, 1, r_meet, 0), 1.5),
        Waypoint(_aloha_action(left_home, 1, r_meet, 0), 0.3),
    ]
    t1 = sum(w.duration for w in stage1)
    status = drive(env, min_jerk_path(env.home_action, stage1), t1, rate)
    actual = env.object_state()[:3]
    target = actual if actual[2] > 0.1 else ALOHA_MEET
    qpos = env.data.qpos.copy()
    l_pre = _aloha_ik(env, "left", target + [-0.12, 0.0, 0.0], toward_right, qpos)
    l_grasp = _aloha_ik(env, "left", target + [-0.008, 0.0, 0.0], toward_right, qpos)
    stage2 = [
        Waypoint(_aloha_action(l_pre, 1, r_meet, 0), 1.0),
        Waypoint(_aloha_action(l_grasp, 1, r_meet, 0), 0.6),
        Waypoint(_aloha_action(l_grasp, 0, r_meet, 0), 0.4),
        Waypoint(_aloha_action(l_grasp, 0, r_meet, 0), 0.4),
    ]
    path = min_jerk_path(env.command, stage2)
    n = int(round(sum(w.duration for w in stage2) * rate))
    for k in range(n):
        status = env.step_until(t1 + (k + 1) / rate, path(k / rate))
    return status


# ---------------------------------------------------------------------------------------------- Franka pick
FRANKA_PINCH = np.array([0.0, 0.0, 0.145])  # the 2F-85 "pinch" site in its base body


def franka_pick(env: MujocoTaskEnv, believed_cube: Sequence[float], rate: float) -> EpisodeStatus:
    """Top-down grasp of the cube where it is believed to be, lift by 15 cm, hold for 1 s."""
    pose = np.asarray(believed_cube, dtype=float)
    yaw = 2.0 * np.arctan2(pose[6], pose[3]) if pose.shape[0] == 7 else 0.0
    down = rot_from_axes([-np.sin(yaw), np.cos(yaw), 0.0], [np.cos(yaw), np.sin(yaw), 0.0])
    idx = np.arange(7)
    qpos = env.data.qpos.copy()

    def ik(pos: np.ndarray) -> np.ndarray:
        qpos[idx] = solve_ik(env.model, qpos, "base", FRANKA_PINCH, pos, down, idx)
        return qpos[idx].copy()

    cube = pose[:3].copy()
    cube[2] = 0.02
    q_pre, q_grasp, q_lift = ik(cube + [0, 0, 0.12]), ik(cube + [0, 0, -0.005]), ik(cube + [0, 0, 0.15])
    waypoints = [
        Waypoint(np.append(q_pre, 1.0), 1.0),
        Waypoint(np.append(q_grasp, 1.0), 0.6),
        Waypoint(np.append(q_grasp, 0.0), 0.5),
        Waypoint(np.append(q_grasp, 0.0), 0.2),
        Waypoint(np.append(q_lift, 0.0), 0.8),
        Waypoint(np.append(q_lift, 0.0), 1.0),
    ]
    return drive(env, min_jerk_path(env.home_action, waypoints), 4.2, rate)
