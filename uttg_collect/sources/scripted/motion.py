"""Cartesian keyframes for the virtual operator: poses per end effector, grippers, min-jerk blends.

A script is a list of phases; each phase computes its goal keyframe when it starts, from the scene at that
instant (so the operator reacts to where the cube really is), and the operator moves there along a
minimum-jerk profile: positions straight, orientations along the geodesic, grippers linearly in the profile.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from uttg_collect.sources.base import SceneView
from uttg_collect.sources.scripted.noise import rotation_from_vector


@dataclass(frozen=True)
class Keyframe:
    """TCP poses ``(E, 4, 4)`` in the robot base frame and normalized grippers ``(G,)``."""

    poses: np.ndarray
    gripper: np.ndarray

    def with_pose(self, index: int, pose: np.ndarray) -> Keyframe:
        poses = self.poses.copy()
        poses[index] = pose
        return Keyframe(poses, self.gripper.copy())

    def with_gripper(self, index: int, value: float) -> Keyframe:
        gripper = self.gripper.copy()
        gripper[index] = value
        return Keyframe(self.poses.copy(), gripper)


#: a phase goal: (scene at the phase start, keyframe the phase starts from) -> keyframe to reach
GoalFn = Callable[[SceneView, Keyframe], Keyframe]


@dataclass(frozen=True)
class Phase:
    """Move to ``goal`` in ``duration``; then, like a person watching the robot, wait (up to a timeout)
    until the arm has arrived (``wait="pose"``) or the grippers have stopped moving (``wait="grip"``)."""

    name: str
    duration: float  # nominal [s]
    goal: GoalFn
    wait: str = ""


def min_jerk(s: float) -> float:
    """Minimum-jerk profile 0 -> 1 on s in [0, 1] (zero velocity and acceleration at both ends)."""
    s = min(1.0, max(0.0, s))
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


def log_so3(rot: np.ndarray) -> np.ndarray:
    """Rotation vector of a rotation matrix (robust near 0; near pi the axis comes from the diagonal)."""
    cos = float(np.clip((np.trace(rot) - 1.0) / 2.0, -1.0, 1.0))
    angle = float(np.arccos(cos))
    skew = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    if angle < 1e-9:
        return 0.5 * skew
    if np.pi - angle < 1e-6:
        axis = np.sqrt(np.maximum(0.0, (np.diag(rot) + 1.0) / 2.0))
        axis[1] = np.copysign(axis[1], rot[0, 1] + rot[1, 0])
        axis[2] = np.copysign(axis[2], rot[0, 2] + rot[2, 0])
        return angle * axis / np.linalg.norm(axis)
    return angle * skew / (2.0 * np.sin(angle))


def exp_so3(w: np.ndarray) -> np.ndarray:
    return rotation_from_vector(w)


def blend(start: Keyframe, goal: Keyframe, s: float) -> Keyframe:
    """Keyframe at profile value ``s`` in [0, 1] between ``start`` and ``goal``."""
    poses = np.empty_like(start.poses)
    for k in range(len(start.poses)):
        a, b = start.poses[k], goal.poses[k]
        poses[k] = np.eye(4)
        poses[k, :3, 3] = a[:3, 3] + s * (b[:3, 3] - a[:3, 3])
        poses[k, :3, :3] = a[:3, :3] @ exp_so3(s * log_so3(a[:3, :3].T @ b[:3, :3]))
    return Keyframe(poses, start.gripper + s * (goal.gripper - start.gripper))


def frame_from_axes(x: np.ndarray | list[float], y: np.ndarray | list[float], position: np.ndarray) -> np.ndarray:
    """4x4 pose whose rotation has columns x, y, x × y (x, y orthonormalized) at ``position``."""
    u = np.asarray(x, dtype=float)
    u = u / np.linalg.norm(u)
    v = np.asarray(y, dtype=float)
    v = v - u * float(u @ v)
    v = v / np.linalg.norm(v)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2] = u, v, np.cross(u, v)
    pose[:3, 3] = position
    return pose


def rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def yaw_of_quat(quat_wxyz: np.ndarray) -> float:
    """Yaw (rotation about world z) of a quaternion w, x, y, z."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    return float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def tcp_from_point(point: np.ndarray, rot: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """The TCP pose that puts tool point ``offset`` (in the TCP frame) at ``point`` with orientation ``rot``."""
    pose = np.eye(4)
    pose[:3, :3] = rot
    pose[:3, 3] = np.asarray(point, dtype=float) - rot @ np.asarray(offset, dtype=float)
    return pose


def point_of_tcp(tcp: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """Where tool point ``offset`` (TCP frame) is for TCP pose ``tcp``."""
    return tcp[:3, 3] + tcp[:3, :3] @ np.asarray(offset, dtype=float)
