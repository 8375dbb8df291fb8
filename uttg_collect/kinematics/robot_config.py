"""A robot as the rest of the product sees it: action layout, limits, end effectors, home, URDF.

``load_robot("aloha")`` reads a packaged parameter file; ``load_robot("path/to/x.yaml")`` a user's one.
The parameter file is checked against its URDF on load (same movable joints, same order, limits no wider
than the URDF's, frames that exist), so a stale file is refused instead of silently driving the wrong joint.

Two vectors exist per robot:

- the *action* vector ``(A,)``: what datasets, the trajectory generator and the sims use. Arm joints in
  SI units, each gripper as one normalized value (0 closed .. 1 open). ALOHA: the 14-D gym-aloha layout.
- the *joint* vector ``(J,)``: every movable URDF joint in URDF (pinocchio) order, SI units, as IK/FK use it.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from uttg_collect.kinematics.errors import RobotConfigError
from uttg_collect.kinematics.package_paths import resolve_uri, urdf_with_resolved_packages
from uttg_collect.kinematics.robot_config_parse import parse_robot_file, robot_search_paths
from uttg_collect.kinematics.robot_config_types import (
    ActionEntry,
    EndEffector,
    GripperSpec,
    JointSpec,
    LimitValue,
)
from uttg_collect.kinematics.robot_defaults import RobotDefaults
from uttg_collect.kinematics.urdf_info import UrdfInfo, kinematic_urdf_text
from uttg_collect.trajectory.limits import JointLimits

__all__ = [
    "ActionEntry",
    "EndEffector",
    "GripperSpec",
    "JointSpec",
    "LimitValue",
    "RobotConfig",
    "RobotDefaults",
    "available_robots",
    "load_robot",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RobotConfig:
    """A validated robot parameter file. Build it with :func:`load_robot`."""

    name: str
    source_path: Path
    urdf: str
    base_frame: str
    joints: tuple[JointSpec, ...]
    action: tuple[ActionEntry, ...]
    grippers: tuple[GripperSpec, ...]
    end_effectors: tuple[EndEffector, ...]
    home_action: np.ndarray
    passive: dict[str, float]
    max_vel_factor: float
    max_acc_factor: float
    max_jerk_factor: float
    description: str
    urdf_info: UrdfInfo
    #: what entry points use unless told otherwise (sim env, dataset fps, cameras, ...)
    defaults: RobotDefaults = RobotDefaults()

    # ---- layout -------------------------------------------------------------------------------------
    @property
    def action_names(self) -> tuple[str, ...]:
        """Names of the action vector's entries, in order."""
        return tuple(a.name for a in self.action)

    @property
    def action_dim(self) -> int:
        return len(self.action)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Movable URDF joints in URDF (pinocchio) order: the IK/FK joint vector."""
        return tuple(j.name for j in self.joints)

    @property
    def num_joints(self) -> int:
        return len(self.joints)

    @property
    def arm_indices(self) -> tuple[int, ...]:
        """Indices of the action vector that are arm joints (SI units)."""
        return tuple(i for i, a in enumerate(self.action) if a.joint is not None)

    @property
    def gripper_indices(self) -> tuple[int, ...]:
        """Indices of the action vector that are normalized grippers (0 closed .. 1 open)."""
        return tuple(i for i, a in enumerate(self.action) if a.gripper is not None)

    @property
    def actuator_groups(self) -> tuple[tuple[int, ...], ...]:
        """Action indices that move together: each arm (end effector chain), each gripper, then the rest.

        Trajectory generators plan each group on its own, so one actuator's fast motion never slows another.
        """
        groups = [tuple(ee.action_indices) for ee in self.end_effectors]
        groups += [(i,) for i in self.gripper_indices]
        used = {i for g in groups for i in g}
        rest = tuple(i for i in range(self.action_dim) if i not in used)
        return tuple(groups + ([rest] if rest else []))

    @property
    def arm_joint_indices(self) -> tuple[int, ...]:
        """For each entry of :attr:`arm_indices`, the index of its joint in the joint vector."""
        return tuple(self.joint_names.index(self.action[i].joint) for i in self.arm_indices)

    def gripper(self, name: str) -> GripperSpec:
        for g in self.grippers:
            if g.name == name:
                return g
        raise KeyError(f"robot '{self.name}' has no gripper '{name}'; grippers: {[g.name for g in self.grippers]}")

    def end_effector(self, name: str) -> EndEffector:
        for ee in self.end_effectors:
            if ee.name == name:
                return ee
        raise KeyError(f"robot '{self.name}' has no end effector '{name}'; have {[e.name for e in self.end_effectors]}")

    # ---- limits -------------------------------------------------------------------------------------
    def action_limits(self, apply_factors: bool = True) -> JointLimits:
        """Limits of the action vector (grippers in normalized units, 1/s, 1/s², 1/s³), factors applied."""
        lower, upper, vel, acc, jerk = [], [], [], [], []
        for entry in self.action:
            if entry.joint is not None:
                j = self._joint_spec(entry.joint)
                lower.append(j.lower)
                upper.append(j.upper)
                vel.append(j.velocity)
                acc.append(j.acceleration.value)
                jerk.append(j.jerk.value)
            else:
                g = self.gripper(entry.gripper)  # type: ignore[arg-type]
                lower.append(0.0)
                upper.append(1.0)
                vel.append(g.velocity.value)
                acc.append(g.acceleration.value)
                jerk.append(g.jerk.value)
        limits = JointLimits(
            np.array(lower), np.array(upper), np.array(vel), np.array(acc), np.array(jerk), names=self.action_names
        )
        return self._factored(limits) if apply_factors else limits

    def joint_limits(self, apply_factors: bool = True) -> JointLimits:
        """Limits of the URDF joint vector (SI units), as the IK solver enforces them."""
        limits = JointLimits(
            lower=np.array([j.lower for j in self.joints]),
            upper=np.array([j.upper for j in self.joints]),
            velocity=np.array([j.velocity for j in self.joints]),
            acceleration=np.array([j.acceleration.value for j in self.joints]),
            jerk=np.array([j.jerk.value for j in self.joints]),
            names=self.joint_names,
        )
        return self._factored(limits) if apply_factors else limits

    def _factored(self, limits: JointLimits) -> JointLimits:
        return limits.scaled(self.max_vel_factor, self.max_acc_factor, self.max_jerk_factor)

    def _joint_spec(self, name: str) -> JointSpec:
        return self.joints[self.joint_names.index(name)]

    # ---- action <-> joint vector -----------------------------------------------------------------------
    @cached_property
    def _layout(self) -> _Layout:
        return _Layout.build(self)

    def action_to_joints(self, action: np.ndarray) -> np.ndarray:
        """``(A,)`` or ``(N, A)`` action → ``(J,)`` or ``(N, J)`` URDF joint vector.

        Grippers are mapped linearly (closed..open) and clipped into the URDF finger limits (gym-aloha's
        0.01844..0.058 m range is wider than the 0.021..0.057 m joint range); passive joints get their value.
        """
        a = np.asarray(action, dtype=float)
        single = a.ndim == 1
        a2 = np.atleast_2d(a)
        if a2.shape[1] != self.action_dim:
            raise ValueError(
                f"action has {a2.shape[1]} entries, robot '{self.name}' expects {self.action_dim} "
                f"({', '.join(self.action_names)})"
            )
        lay = self._layout
        q = np.tile(lay.passive, (a2.shape[0], 1))
        q[:, lay.arm_joint] = a2[:, lay.arm_action]
        for g_action, g_joints, closed, span, lo, hi in lay.grippers:
            q[:, g_joints] = np.clip(closed + a2[:, g_action, None] * span, lo, hi)
        return q[0] if single else q

    def joints_to_action(self, q: np.ndarray) -> np.ndarray:
        """``(J,)`` or ``(N, J)`` URDF joint vector → ``(A,)`` or ``(N, A)`` action (gripper from its first joint)."""
        q = np.asarray(q, dtype=float)
        single = q.ndim == 1
        q2 = np.atleast_2d(q)
        if q2.shape[1] != self.num_joints:
            raise ValueError(
                f"joint vector has {q2.shape[1]} entries, robot '{self.name}' has {self.num_joints} "
                f"movable URDF joints ({', '.join(self.joint_names)})"
            )
        lay = self._layout
        a = np.empty((q2.shape[0], self.action_dim))
        a[:, lay.arm_action] = q2[:, lay.arm_joint]
        for g_action, g_joints, closed, span, _, _ in lay.grippers:
            a[:, g_action] = (q2[:, g_joints[0]] - closed[0]) / span[0]
        return a[0] if single else a

    @property
    def home_joints(self) -> np.ndarray:
        """Home configuration as a URDF joint vector ``(J,)``."""
        return self.action_to_joints(self.home_action)

    # ---- files --------------------------------------------------------------------------------------
    def urdf_source(self) -> Path:
        """The URDF file the parameter file names (``package://`` and relative paths resolved)."""
        return resolve_uri(self.urdf, self.source_path.parent)

    def urdf_path(self) -> Path:
        """A URDF usable without ROS: the file itself, or a cached copy with ``package://`` mesh paths resolved."""
        return urdf_with_resolved_packages(self.urdf_source())

    def kinematic_urdf(self) -> str:
        """URDF text without visual/collision geometry (what IK and FK load)."""
        return kinematic_urdf_text(self.urdf_source().read_text(encoding="utf-8"))


@dataclass(frozen=True)
class _Layout:
    """Index arrays for fast action <-> joint conversion (computed once per config)."""

    arm_action: np.ndarray
    arm_joint: np.ndarray
    passive: np.ndarray
    grippers: tuple[tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], ...]

    @classmethod
    def build(cls, robot: RobotConfig) -> _Layout:
        names = robot.joint_names
        lower = np.array([j.lower for j in robot.joints])
        upper = np.array([j.upper for j in robot.joints])
        grippers = []
        for i in robot.gripper_indices:
            g = robot.gripper(robot.action[i].gripper)  # type: ignore[arg-type]
            cols = np.array([names.index(j) for j in g.joints])
            grippers.append((i, cols, g.closed, g.open - g.closed, lower[cols], upper[cols]))
        return cls(
            arm_action=np.array(robot.arm_indices, dtype=int),
            arm_joint=np.array(robot.arm_joint_indices, dtype=int),
            passive=np.array([robot.passive.get(n, 0.0) for n in names]),
            grippers=tuple(grippers),
        )


def available_robots() -> dict[str, Path]:
    """Robot names findable by :func:`load_robot`, with the file each name resolves to."""
    found: dict[str, Path] = {}
    for directory in robot_search_paths():
        if directory.is_dir():
            for f in sorted(directory.glob("*.yaml")):
                found.setdefault(f.stem, f)
    return found


def find_robot_file(name_or_path: str | Path) -> Path:
    """A parameter file's path: an existing path as is, else a name looked up in :func:`robot_search_paths`."""
    candidate = Path(name_or_path).expanduser()
    if candidate.suffix in (".yaml", ".yml") or candidate.is_file() or len(candidate.parts) > 1:
        if not candidate.is_file():
            raise RobotConfigError(
                f"{candidate}: robot parameter file not found; create it with "
                f"`uttg-config generate --urdf ROBOT.urdf --out {candidate}`"
            )
        return candidate
    robots = available_robots()
    if str(name_or_path) in robots:
        return robots[str(name_or_path)]
    raise RobotConfigError(
        f"unknown robot '{name_or_path}': known robots are {sorted(robots)} (searched "
        f"{[str(p) for p in robot_search_paths()]}); give a path to a .yaml file or create one with "
        f"`uttg-config generate --urdf ROBOT.urdf --out configs/robots/{name_or_path}.yaml`"
    )


def load_robot(name_or_path: str | Path) -> RobotConfig:
    """Load and validate a robot parameter file by name (``"aloha"``, ``"franka"``) or path."""
    path = find_robot_file(name_or_path).resolve()
    fields = parse_robot_file(path)
    config = RobotConfig(**fields)
    log.debug(
        "loaded robot '%s' from %s (%d actions, %d URDF joints)",
        config.name,
        path,
        config.action_dim,
        config.num_joints,
    )
    return config
