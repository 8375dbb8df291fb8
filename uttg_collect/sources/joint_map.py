"""How a leader arm's readings become robot joint values: per-joint sign, scale and offset, or leader FK.

- :class:`JointMapper` (same kinematics): ``q[name] = sign * scale * action[key] + offset`` for each entry;
  entries left out keep the robot's home value. With no entries at all, each action name ``n`` reads key
  ``n`` or ``n.pos`` (LeRobot's convention) unchanged.
- :class:`FkMapper` (different kinematics): the same map builds the *leader's* action vector, its FK gives
  TCP poses, and those become pose targets for the follower's IK, either anchored (the follower's TCP moves
  as the leader's moves from where both were at the episode start, rotated by ``base_from_leader``) or
  absolute (``base_from_leader @ leader TCP``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uttg_collect.sources.base import SourceConfigError


@dataclass
class JointMapEntry:
    """One action value: ``name`` (action name) ``= sign * scale * reading[key] + offset``."""

    name: str
    key: str
    sign: float = 1.0
    scale: float = 1.0
    offset: float = 0.0


def _value(reading: Mapping[str, object], key: str) -> float:
    raw: Any = reading[key]  # a number, a numpy scalar or a 0-d torch tensor (LeRobot's action dict is untyped)
    value = float(raw.item() if hasattr(raw, "item") else raw)
    if not math.isfinite(value):
        raise ValueError(f"leader reading {key!r} is {value}")
    return value


class JointMapper:
    """Teleoperator action dict -> action vector (see module docstring)."""

    def __init__(self, entries: Sequence[JointMapEntry], names: Sequence[str], home: np.ndarray) -> None:
        self.names = tuple(names)
        self.home = np.asarray(home, dtype=float).copy()
        unknown = [e.name for e in entries if e.name not in self.names]
        if unknown:
            raise SourceConfigError(f"joint_map names {unknown} are not actions of the robot ({', '.join(self.names)})")
        self.entries = list(entries)
        self._resolved: list[tuple[int, str, float, float]] | None = None

    def check(self, reading: Mapping[str, object]) -> None:
        """Resolve the map against a first reading; ``SourceConfigError`` lists the keys the leader has."""
        entries = self.entries or [
            JointMapEntry(n, n if n in reading else f"{n}.pos")
            for n in self.names
            if n in reading or f"{n}.pos" in reading
        ]
        missing = [e.key for e in entries if e.key not in reading]
        if missing or not entries:
            raise SourceConfigError(
                f"the leader's readings have no key(s) {missing or '(none matched the robot actions)'}; it "
                f"sends {sorted(reading)}. Give --source.joint_map entries {{name, key, sign, scale, offset}}"
            )
        self._resolved = [(self.names.index(e.name), e.key, e.sign * e.scale, e.offset) for e in entries]

    def map(self, reading: Mapping[str, object]) -> np.ndarray:
        if self._resolved is None:
            self.check(reading)
        q = self.home.copy()
        for index, key, gain, offset in self._resolved:  # type: ignore[union-attr]
            q[index] = gain * _value(reading, key) + offset
        return q


class FkMapper:
    """Leader readings -> follower pose targets through the leader's FK (see module docstring)."""

    def __init__(
        self,
        joints: JointMapper,
        fk: Callable[[np.ndarray], np.ndarray],
        gripper_indices: Sequence[int],
        base_from_leader: np.ndarray | None = None,
        anchored: bool = True,
    ) -> None:
        self.joints = joints
        self.fk = fk
        self.gripper_indices = list(gripper_indices)
        self.base_from_leader = np.eye(4) if base_from_leader is None else np.asarray(base_from_leader, dtype=float)
        self.anchored = anchored
        self._anchor: tuple[np.ndarray, np.ndarray] | None = None
        self._follower_start: np.ndarray | None = None

    def start(self, follower_tcp: np.ndarray) -> None:
        """New episode: the next reading and the follower's current TCP poses are the anchors."""
        self._follower_start = np.asarray(follower_tcp, dtype=float)
        self._anchor = None

    def map(self, reading: Mapping[str, object]) -> tuple[np.ndarray, np.ndarray | None]:
        leader = self.joints.map(reading)
        poses = np.asarray(self.fk(leader), dtype=float)
        gripper = np.clip(leader[self.gripper_indices], 0.0, 1.0) if self.gripper_indices else None
        rot = self.base_from_leader[:3, :3]
        if not self.anchored or self._follower_start is None:
            return self.base_from_leader @ poses, gripper
        if self._anchor is None:
            self._anchor = (poses[:, :3, 3].copy(), poses[:, :3, :3].copy())
        p0, r0 = self._anchor
        out = self._follower_start.copy()
        for k in range(len(poses)):
            out[k, :3, 3] = self._follower_start[k, :3, 3] + rot @ (poses[k, :3, 3] - p0[k])
            delta = rot @ poses[k, :3, :3] @ r0[k].T @ rot.T
            out[k, :3, :3] = delta @ self._follower_start[k, :3, :3]
        return out, gripper
