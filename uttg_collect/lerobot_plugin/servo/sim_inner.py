"""What the servo does differently when its inner robot is a uttg sim robot (``uttg_sim_aloha``/``_franka``).

- The sim advances ``1/fps`` simulated seconds per ``send_action``; under the servo it receives one write per
  output tick, so its ``fps`` becomes the servo's ``rate_out`` (one command per step, simulated time = wall
  time while the servo keeps up).
- lerobot-record's episode announcements reset its scene (in the servo process, see ``ServoHost.announce``):
  the servo then starts a new episode from the reset joints instead of sending the old plan into the new scene.
- The ``uttg`` teleoperator in LeRobot's process watches the scene through a proxy (:mod:`.sim_link`) that
  asks for :meth:`snapshot` here.
- Each episode's task outcome (max reward, success) is logged when the next one starts and at disconnect.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from typing import Any

import numpy as np

from uttg_collect.lerobot_plugin.config_sim_robot import UttgSimRobotConfig
from uttg_collect.lerobot_plugin.errors import PluginConfigError
from uttg_collect.lerobot_plugin.registry import SceneSnapshot
from uttg_collect.lerobot_plugin.sim_robot import UttgSimRobot

logger = logging.getLogger(__name__)


def adapt_inner_config(config: Any, rate_out: float) -> Any:
    """A uttg sim robot's config stepped once per servo tick; any other robot's unchanged."""
    if not isinstance(config, UttgSimRobotConfig):
        return config
    if abs(rate_out - round(rate_out)) > 1e-9:
        raise PluginConfigError(
            f"--robot.generator.rate_out={rate_out:g}: a uttg sim robot steps a whole number of times per "
            "second; give an integer rate"
        )
    return replace(config, fps=int(round(rate_out)), rate_out=float(rate_out))


class SimInner:
    """The servo's view of a uttg sim inner robot (see module docstring)."""

    def __init__(self, robot: UttgSimRobot) -> None:
        self.robot = robot
        self._resets = -1
        self._measured = np.zeros(0)

    @classmethod
    def of(cls, robot: Any) -> SimInner | None:
        return cls(robot) if isinstance(robot, UttgSimRobot) else None

    def follow(self) -> None:
        """The current scene is the one the servo's episode started from."""
        self._resets = self.robot.snapshot().resets

    def snapshot(self) -> SceneSnapshot:
        return self.robot.snapshot()

    def reset_seen(self) -> bool:
        """True once after each scene reset (call under the bus lock, before writing)."""
        snap = self.robot.snapshot()
        if snap.resets == self._resets:
            return False
        self._resets, self._measured = snap.resets, snap.measured.copy()
        return True

    def measured(self) -> np.ndarray:
        """The joints of the scene found by the last :meth:`reset_seen`."""
        return self._measured

    def apply_pending(self) -> None:
        """Let an announced scene reset happen now (the sim robot applies it on its next call)."""
        self.robot.get_observation()

    def log_outcome(self, when: str) -> None:
        env = getattr(self.robot, "_env", None)  # the task's score: not part of the Robot API
        if env is not None:
            status = env.status()
            logger.info(
                "uttg_servo: sim episode %d %s: max reward %g, success %s",
                self.robot.episode,
                when,
                status.max_reward,
                status.success,
            )
