"""The link between a running uttg sim robot and the ``uttg`` teleoperator: a registry of sim robots by id.

Why it exists: LeRobot hands a teleoperator no handle on the robot, yet the scripted operator must see the
simulated scene (where the cube is), and a simulated clock needs the robot's simulated time. So each uttg sim
robot registers itself here under its ``--robot.id`` when it is constructed (LeRobot's CLIs construct the
robot before they connect the teleoperator), and the teleoperator looks it up under ``--teleop.sim_robot_id``
when it connects. Both ids default to None, which is its own key: ``--robot.type=uttg_sim_aloha
--teleop.type=uttg`` link without any flag; give both the same id to run several pairs in one process.

What the teleoperator may do through the link (:class:`SimLink`): read the robot's description, read a
consistent :class:`SceneSnapshot` (published by the robot after every reset and every ``send_action``), and
install a scene provider (a replay source's recorded initial scenes). It never touches MuJoCo data.

The process-wide instance is :data:`SIM_ROBOTS`; robots and the teleoperator take a registry argument so that
tests (or an embedding program) can use their own.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from uttg_collect.lerobot_plugin.errors import SimRobotIdInUseError, SimRobotNotFoundError

#: episode index -> object poses to reset the scene to (e.g. ``{"cube_pose": (7,)}``), or None for the seed's
SceneProvider = Callable[[int], Mapping[str, np.ndarray] | None]


@dataclass(frozen=True)
class SceneSnapshot:
    """The scene at one instant, as the teleoperator may see it (copied, so safe to read from any thread).

    ``episode`` counts scene resets (the dataset's episode index under ``lerobot-record``), ``time`` is the
    simulated time since that reset [s], ``measured`` the robot's joints in the action layout ``(A,)``,
    ``objects`` the task objects' free-joint poses ``(K*7,)``, ``scene`` the episode's initial conditions,
    ``resets`` how many scene resets happened so far (a re-recorded episode keeps its index, not this count).
    """

    episode: int
    time: float
    measured: np.ndarray
    objects: np.ndarray
    scene: dict = field(default_factory=dict)
    resets: int = 0


class SimLink(Protocol):
    """What a uttg sim robot offers the teleoperator (implemented by ``UttgSimRobot``)."""

    @property
    def robot_model(self) -> str:
        """Kinematic model name (``aloha``, ``franka``): limits, IK and FK come from it."""
        ...

    @property
    def env_name(self) -> str:
        """The MuJoCo task (``aloha_transfer_cube``...): the scripted operator picks its script from it."""
        ...

    @property
    def action_keys(self) -> tuple[str, ...]:
        """The robot's ``action_features`` keys, in action-vector order."""
        ...

    @property
    def home_action(self) -> np.ndarray: ...

    @property
    def is_connected(self) -> bool: ...

    def snapshot(self) -> SceneSnapshot:
        """The latest published scene; raises ``DeviceNotConnectedError`` before ``connect()``."""
        ...

    def set_scene_provider(self, provider: SceneProvider | None) -> None:
        """Take each episode's initial object poses from ``provider`` (None: back to the robot's own)."""
        ...


def _key(robot_id: str | None) -> str:
    return "<no id>" if robot_id is None else str(robot_id)


class SimRobotRegistry:
    """Running uttg sim robots by id (weak references: a robot that is gone drops out by itself)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._robots: dict[str, weakref.ReferenceType] = {}

    def register(self, robot_id: str | None, robot: SimLink) -> None:
        """Make ``robot`` the sim robot of ``robot_id``; refused while another one with that id is connected."""
        key = _key(robot_id)
        with self._lock:
            old = self._robots.get(key)
            current = old() if old is not None else None
            if current is not None and current is not robot and current.is_connected:
                raise SimRobotIdInUseError(
                    f"a connected uttg sim robot already has id {key!r}; give each robot its own --robot.id "
                    "(and the teleoperator the matching --teleop.sim_robot_id)"
                )
            self._robots[key] = weakref.ref(robot)

    def unregister(self, robot_id: str | None, robot: SimLink) -> None:
        key = _key(robot_id)
        with self._lock:
            ref = self._robots.get(key)
            if ref is not None and ref() in (robot, None):
                del self._robots[key]

    def find(self, robot_id: str | None) -> SimLink | None:
        """The sim robot registered as ``robot_id``, or None (the teleoperator then drives a real robot)."""
        with self._lock:
            ref = self._robots.get(_key(robot_id))
            return ref() if ref is not None else None

    def require(self, robot_id: str | None, why: str) -> SimLink:
        """Like :meth:`find`, but a missing robot is an error naming the ids that do exist."""
        robot = self.find(robot_id)
        if robot is None:
            known = self.ids()
            raise SimRobotNotFoundError(
                f"{why} needs a uttg sim robot (--robot.type=uttg_sim_aloha or uttg_sim_franka) with id "
                f"{_key(robot_id)!r}; running sim robots: {known or 'none'}. "
                "Match --teleop.sim_robot_id to --robot.id."
            )
        return robot

    def ids(self) -> list[str]:
        with self._lock:
            return sorted(key for key, ref in self._robots.items() if ref() is not None)


#: the process-wide registry LeRobot's CLIs use
SIM_ROBOTS = SimRobotRegistry()
