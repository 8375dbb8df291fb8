"""Object poses as 7-vectors ``x, y, z, qw, qx, qy, qz`` (MuJoCo free-joint order, as in the shared npz)."""

from __future__ import annotations

import numpy as np

from uttg_collect.envs.errors import InvalidSceneError

IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])


def validated_pose(pose: np.ndarray | list[float], name: str) -> np.ndarray:
    """A float copy with a unit quaternion; 3 values mean a position with identity orientation."""
    arr = np.asarray(pose, dtype=float).reshape(-1)
    if arr.shape == (3,):
        arr = np.concatenate([arr, IDENTITY_QUAT])
    if arr.shape != (7,):
        raise InvalidSceneError(f"{name} must be x, y, z[, qw, qx, qy, qz]; got {arr.shape[0]} values")
    if not np.all(np.isfinite(arr)):
        raise InvalidSceneError(f"{name} has non-finite values: {arr.tolist()}")
    norm = float(np.linalg.norm(arr[3:]))
    if norm < 1e-9:
        raise InvalidSceneError(f"{name} has a zero quaternion; use 1, 0, 0, 0 for no rotation")
    arr[3:] /= norm
    return arr


def yaw_quat(yaw: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation by ``yaw`` about the world z axis."""
    return np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


def uniform_position(rng: np.random.RandomState, low: list[float], high: list[float]) -> np.ndarray:
    """Position drawn uniformly in a box, one ``rng.uniform`` call for all three axes."""
    return rng.uniform(np.asarray(low, dtype=float), np.asarray(high, dtype=float))
