"""The ``uttg`` teleoperator's link to a uttg sim robot that runs inside the servo process.

A scripted operator watches the simulated scene, and the teleoperator finds its sim robot in the registry
by ``--robot.id`` (:mod:`~uttg_collect.lerobot_plugin.registry`). Under ``uttg_servo`` that robot lives in
the servo process, so ``uttg_servo`` registers this proxy under the inner robot's id instead: its
description comes from an unconnected copy of the inner robot, its snapshots from the servo process.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from lerobot.utils.errors import DeviceNotConnectedError

from uttg_collect.lerobot_plugin.errors import PluginConfigError
from uttg_collect.lerobot_plugin.registry import SceneProvider, SceneSnapshot
from uttg_collect.lerobot_plugin.sim_robot import UttgSimRobot


class ServoSimLink:
    """:class:`~uttg_collect.lerobot_plugin.registry.SimLink` of a sim robot in the servo process."""

    def __init__(self, described: UttgSimRobot, snapshot: Callable[[], Any], connected: Callable[[], bool]) -> None:
        self._described = described
        self._snapshot = snapshot
        self._connected = connected

    @property
    def robot_model(self) -> str:
        return self._described.robot_model

    @property
    def env_name(self) -> str:
        return self._described.env_name

    @property
    def action_keys(self) -> tuple[str, ...]:
        return self._described.action_keys

    @property
    def home_action(self) -> np.ndarray:
        return self._described.home_action

    @property
    def is_connected(self) -> bool:
        return self._connected()

    def snapshot(self) -> SceneSnapshot:
        if not self._connected():
            raise DeviceNotConnectedError("uttg_servo is not connected: no scene to look at yet")
        snap = self._snapshot()
        if snap is None:
            raise DeviceNotConnectedError("uttg_servo: the servo process has no sim robot")
        return snap

    def set_scene_provider(self, provider: SceneProvider | None) -> None:
        """Recorded initial scenes (a replay source's) cannot reach the servo process: refused, not ignored."""
        if provider is not None and provider(self._described.episode):
            raise PluginConfigError(
                "a replay source's recorded scenes cannot be set on a sim robot inside uttg_servo; record with "
                "--robot.type=uttg_sim_aloha directly, or use --teleop.source.type=scripted"
            )
