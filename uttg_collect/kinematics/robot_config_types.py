"""Plain records that make up a :class:`~uttg_collect.kinematics.robot_config.RobotConfig`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LimitValue:
    """A limit with where it came from (``urdf``, ``franka-fci``, ``project-chosen``, ...)."""

    value: float
    source: str


@dataclass(frozen=True)
class JointSpec:
    """One movable URDF joint with the limits the planner uses (SI units)."""

    name: str
    type: str
    lower: float
    upper: float
    velocity: float
    acceleration: LimitValue
    jerk: LimitValue


@dataclass(frozen=True)
class GripperSpec:
    """A gripper driven by one normalized action value ``g``: joint k = closed[k] + g (open[k] - closed[k]).

    ``velocity``/``acceleration``/``jerk`` are in normalized units (1/s, 1/s², 1/s³).
    """

    name: str
    joints: tuple[str, ...]
    closed: np.ndarray
    open: np.ndarray
    velocity: LimitValue
    acceleration: LimitValue
    jerk: LimitValue

    def to_joint_positions(self, g: float) -> np.ndarray:
        """Finger joint positions ``(k,)`` for normalized opening ``g`` (not clipped)."""
        return self.closed + float(g) * (self.open - self.closed)

    def to_normalized(self, first_joint_position: float) -> float:
        """Normalized opening from the first finger joint's position."""
        return float((first_joint_position - self.closed[0]) / (self.open[0] - self.closed[0]))


@dataclass(frozen=True)
class EndEffector:
    """An IK target point: a URDF frame plus a TCP offset ``(4, 4)`` expressed in that frame.

    ``action_indices`` are the arm entries of the action vector that move this end effector.
    """

    name: str
    frame: str
    tcp_offset: np.ndarray
    action_indices: tuple[int, ...]


@dataclass(frozen=True)
class ActionEntry:
    """One action-vector entry: either an arm ``joint`` (URDF name) or a ``gripper`` (gripper name)."""

    name: str
    joint: str | None = None
    gripper: str | None = None
