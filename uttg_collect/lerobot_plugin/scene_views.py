"""What the teleoperator's source may see of the scene (``sources.base.SceneView``), with or without a sim.

- :class:`LinkedSceneView`: a uttg sim robot's published snapshot (thread-safe; never the live MuJoCo data).
- :class:`RestingSceneView`: a robot the teleoperator cannot observe (a real LeRobot robot): it is assumed at
  its home posture, with no task objects. Only pose mappings that anchor to the robot's start use it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from uttg_collect.lerobot_plugin.registry import SimLink

Fk = Callable[[np.ndarray], np.ndarray]


class LinkedSceneView:
    def __init__(self, link: SimLink, fk: Fk) -> None:
        self._link = link
        self._fk = fk

    @property
    def time(self) -> float:
        return self._link.snapshot().time

    def object_state(self) -> np.ndarray:
        return self._link.snapshot().objects.copy()

    def measured_action(self) -> np.ndarray:
        return self._link.snapshot().measured.copy()

    def tcp_poses(self) -> np.ndarray:
        return self._fk(self.measured_action())


class RestingSceneView:
    def __init__(self, home: np.ndarray, fk: Fk) -> None:
        self._home = np.asarray(home, dtype=float)
        self._fk = fk

    @property
    def time(self) -> float:
        return 0.0

    def object_state(self) -> np.ndarray:
        return np.zeros(0)

    def measured_action(self) -> np.ndarray:
        return self._home.copy()

    def tcp_poses(self) -> np.ndarray:
        return self._fk(self._home)
