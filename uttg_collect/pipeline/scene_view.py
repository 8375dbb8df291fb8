"""The scene as sources may see it (:class:`uttg_collect.sources.base.SceneView`), on either clock.

On the simulated clock the view reads the env directly (the loop and the source share one thread). On the wall
clock the servo thread publishes a small snapshot every tick and sources read that, never the live
``MjData`` that the servo thread is stepping.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numpy as np


class EnvSceneView:
    """Reads ``env`` (a ``MujocoTaskEnv``) directly; TCP poses from ``fk(action) -> (E, 4, 4)``."""

    def __init__(self, env: Any, fk: Callable[[np.ndarray], np.ndarray]) -> None:
        self._env = env
        self._fk = fk

    @property
    def time(self) -> float:
        return float(self._env.time)

    def object_state(self) -> np.ndarray:
        return np.asarray(self._env.object_state(), dtype=float).copy()

    def measured_action(self) -> np.ndarray:
        return self._env.observe(render=False).qpos.copy()

    def tcp_poses(self) -> np.ndarray:
        return self._fk(self.measured_action())


class SnapshotSceneView:
    """A thread-safe copy of the scene, ``publish``-ed by the servo thread and read by source threads."""

    def __init__(self, fk: Callable[[np.ndarray], np.ndarray]) -> None:
        self._fk = fk
        self._lock = threading.Lock()
        self._t = 0.0
        self._action: np.ndarray = np.zeros(0)
        self._objects: np.ndarray = np.zeros(0)

    def publish(self, t: float, measured_action: np.ndarray, object_state: np.ndarray) -> None:
        action, objects = np.array(measured_action, dtype=float), np.array(object_state, dtype=float)
        with self._lock:
            self._t, self._action, self._objects = float(t), action, objects

    @property
    def time(self) -> float:
        with self._lock:
            return self._t

    def object_state(self) -> np.ndarray:
        with self._lock:
            return self._objects.copy()

    def measured_action(self) -> np.ndarray:
        with self._lock:
            return self._action.copy()

    def tcp_poses(self) -> np.ndarray:
        return self._fk(self.measured_action())
