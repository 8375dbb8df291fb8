"""Hold to move: each arm follows its hand's motion relative to where the hand was when the clutch engaged.

While the clutch is released the arm's target stays where it is, so the operator can re-position the hand
(the "ratchet" of a mouse lifted off the table). At every engage the current device pose and the arm's
current target become the new anchors, so re-engaging never jumps the arm (LeRobot #4046 is that bug). While
engaged::

    target.p = anchor_target.p + scale * R_bd (p - anchor_device.p)
    target.R = R_bd (R anchor_device.R^T) R_bd^T anchor_target.R

``R_bd`` turns XR reference-space axes (x right, y up, -z ahead of the operator) into robot base axes (x ahead,
y left, z up) for an operator standing behind the robot facing its +x, then turned by ``operator_yaw_deg``.

**Pose-jump rejection.** A device pose that moved more than :data:`JUMP_M` or turned more than
:data:`JUMP_RAD` since the same hand's previous pose (received less than :data:`JUMP_WINDOW_S` before) is a
tracking glitch, not a hand: the sample is dropped (counted as ``dropped_pose_jump``) and the clutch
re-anchors on the next pose, so the glitch never reaches the robot. A hand moving at 3 m/s covers 10 cm in 33
ms (one phone frame), so the thresholds leave real motion alone at 30 Hz and above.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

JUMP_M = 0.10
JUMP_RAD = math.radians(45.0)
JUMP_WINDOW_S = 0.25

#: XR reference space -> robot base (operator behind the robot, facing the robot's +x)
BASE_FROM_XR = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def base_from_xr(operator_yaw_deg: float = 0.0) -> np.ndarray:
    """``R_bd`` (3, 3): :data:`BASE_FROM_XR` turned about the robot's z by ``operator_yaw_deg``."""
    a = math.radians(operator_yaw_deg)
    yaw = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return yaw @ BASE_FROM_XR


def rotation_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle [rad] of the rotation between the 3x3 rotations ``a`` and ``b``."""
    c = (float(np.trace(a.T @ b)) - 1.0) / 2.0
    return math.acos(max(-1.0, min(1.0, c)))


@dataclass
class ArmClutch:
    """The clutch of one arm; ``target`` (4, 4) is the arm's current TCP target in the robot base frame."""

    target: np.ndarray
    scale: float = 1.0
    r_bd: np.ndarray = field(default_factory=lambda: BASE_FROM_XR.copy())
    _anchor: tuple[np.ndarray, np.ndarray] | None = None  # (device pose, target) at engage
    _last: tuple[np.ndarray, float] | None = None  # previous device pose and its time [s]

    def reset(self, target: np.ndarray) -> None:
        """A new episode: hold ``target`` until the next engage."""
        self.target = np.array(target, dtype=float)
        self._anchor = None
        self._last = None

    def jumped(self, device: np.ndarray, t: float) -> bool:
        """True when ``device`` jumped from the previous pose (see module docstring); changes nothing."""
        last = self._last
        if last is None or not 0.0 <= t - last[1] <= JUMP_WINDOW_S:
            return False
        moved = float(np.linalg.norm(device[:3, 3] - last[0][:3, 3]))
        return moved > JUMP_M or rotation_angle(device[:3, :3], last[0][:3, :3]) > JUMP_RAD

    def glitch(self, device: np.ndarray, t: float) -> None:
        """A rejected pose: compare the next one with it, and re-anchor at the next engaged pose."""
        self._last = (device.copy(), t)
        self._anchor = None

    def update(self, device: np.ndarray, engaged: bool, t: float) -> bool:
        """Follow ``device`` (4, 4, XR space) at device time ``t``; True when the target moved."""
        self._last = (device.copy(), t)
        if not engaged:
            self._anchor = None
            return False
        if self._anchor is None:
            self._anchor = (device.copy(), self.target.copy())
            return False
        d0, t0 = self._anchor
        target = np.eye(4)
        target[:3, 3] = t0[:3, 3] + self.scale * self.r_bd @ (device[:3, 3] - d0[:3, 3])
        delta = self.r_bd @ (device[:3, :3] @ d0[:3, :3].T) @ self.r_bd.T
        target[:3, :3] = delta @ t0[:3, :3]
        self.target = target
        return True
