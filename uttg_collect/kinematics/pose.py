"""Homogeneous transforms: checking incoming poses, building TCP offsets, measuring pose errors.

Poses are ``(4, 4)`` float arrays ``[[R, p], [0, 0, 0, 1]]``; rpy is URDF's fixed-axis roll-pitch-yaw
(R = Rz(yaw) Ry(pitch) Rx(roll)).
"""

from __future__ import annotations

import math

import numpy as np

from uttg_collect.kinematics.errors import InvalidPoseError

ORTHONORMAL_TOL = 1e-4
_EYE3 = np.eye(3)
_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])


def rotation_from_rpy(rpy: np.ndarray) -> np.ndarray:
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rpy_from_rotation(rot: np.ndarray) -> np.ndarray:
    pitch = np.arctan2(-rot[2, 0], np.hypot(rot[0, 0], rot[1, 0]))
    if abs(np.cos(pitch)) < 1e-9:  # gimbal lock: put everything in yaw
        return np.array([0.0, pitch, np.arctan2(-rot[0, 1], rot[1, 1])])
    return np.array([np.arctan2(rot[2, 1], rot[2, 2]), pitch, np.arctan2(rot[1, 0], rot[0, 0])])


def pose_from_xyz_rpy(xyz: np.ndarray, rpy: np.ndarray) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = rotation_from_rpy(rpy)
    pose[:3, 3] = np.asarray(xyz, dtype=float)
    return pose


def validate_pose(pose: np.ndarray, what: str = "pose") -> np.ndarray:
    """``pose`` as a float ``(4, 4)`` array, or ``InvalidPoseError`` saying what is wrong with it."""
    arr = np.asarray(pose, dtype=float)
    if arr.shape != (4, 4):
        raise InvalidPoseError(f"{what}: expected a 4x4 homogeneous matrix, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise InvalidPoseError(f"{what}: contains NaN or inf; drop the sample or fix the pose source")
    if arr[3, 0] != 0.0 or arr[3, 1] != 0.0 or arr[3, 2] != 0.0 or arr[3, 3] != 1.0:
        raise InvalidPoseError(f"{what}: last row is {arr[3].tolist()}, must be [0, 0, 0, 1]")
    rot = arr[:3, :3]
    err = float(np.abs(rot.T @ rot - _EYE3).max())
    if err > ORTHONORMAL_TOL or np.linalg.det(rot) < 0:
        raise InvalidPoseError(
            f"{what}: rotation block is not orthonormal with det +1 (|RᵀR - I| = {err:.2e}, "
            f"det = {np.linalg.det(rot):.4f}); re-orthonormalize it (e.g. via a quaternion) before sending"
        )
    return arr


def _is_valid(m: list[list[float]]) -> bool:
    """Fast scalar check of one pose given as nested lists (no numpy call overhead on the hot path)."""
    r0, r1, r2, last = m
    if last != [0.0, 0.0, 0.0, 1.0]:
        return False
    for x in r0 + r1 + r2:
        if not math.isfinite(x):
            return False
    a0, a1, a2 = r0[0], r0[1], r0[2]
    b0, b1, b2 = r1[0], r1[1], r1[2]
    c0, c1, c2 = r2[0], r2[1], r2[2]
    worst = max(
        abs(a0 * a0 + a1 * a1 + a2 * a2 - 1.0),
        abs(b0 * b0 + b1 * b1 + b2 * b2 - 1.0),
        abs(c0 * c0 + c1 * c1 + c2 * c2 - 1.0),
        abs(a0 * b0 + a1 * b1 + a2 * b2),
        abs(a0 * c0 + a1 * c1 + a2 * c2),
        abs(b0 * c0 + b1 * c1 + b2 * c2),
    )
    det = a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)
    return worst <= ORTHONORMAL_TOL and det > 0.0


def validate_poses(poses: np.ndarray, names: list[str]) -> np.ndarray:
    """Batch :func:`validate_pose` for ``(E, 4, 4)``; the error names the first bad pose (``names[k]``)."""
    arr = np.asarray(poses, dtype=float)
    if arr.ndim != 3 or arr.shape[1:] != (4, 4) or not all(_is_valid(m) for m in arr.tolist()):
        for k, name in enumerate(names):
            validate_pose(arr[k], what=name)
    return arr


def rotation_angle(rot: np.ndarray) -> float:
    """Angle (rad) of a rotation matrix, robust near 0 and π."""
    cos = (np.trace(rot) - 1.0) / 2.0
    skew = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    return float(np.arctan2(np.linalg.norm(skew) / 2.0, cos))


def pose_error(actual: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    """Position error (m) and rotation error (rad) between two ``(4, 4)`` poses."""
    pos = float(np.linalg.norm(actual[:3, 3] - target[:3, 3]))
    return pos, rotation_angle(actual[:3, :3].T @ target[:3, :3])
