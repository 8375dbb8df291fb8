"""The ``uttg`` teleoperator: an inner source, IK, Kalman predictor and UTTG generator behind LeRobot's API.

``get_action()`` returns the generator's joint command at call time, keyed exactly like the robot's
``action_features``, from the project's one command pipeline (:mod:`uttg_collect.pipeline.command_pipeline`).
With a uttg sim robot and scripted/replay input it runs on the robot's simulated clock inside
``get_action()``; otherwise on its own input and servo threads on the wall clock, planning in a child
process (:mod:`teleop_clock`). If the input dies, ``get_action()`` keeps answering with a command
that decelerates to rest and holds, and the reason is logged.
"""

from __future__ import annotations

import logging
from typing import Any

from lerobot.teleoperators.teleoperator import Teleoperator
from lerobot.utils.errors import DeviceAlreadyConnectedError, DeviceNotConnectedError

from uttg_collect.lerobot_plugin.config_uttg import UttgConfig
from uttg_collect.lerobot_plugin.registry import SIM_ROBOTS, SimRobotRegistry

logger = logging.getLogger(__name__)


class Uttg(Teleoperator):
    config_class = UttgConfig
    name = "uttg"

    def __init__(self, config: UttgConfig, registry: SimRobotRegistry = SIM_ROBOTS) -> None:
        super().__init__(config)
        self.config = config
        self._registry = registry
        self._session: Any = None

    @property
    def action_features(self) -> dict[str, type]:
        """``{key: float}`` for the robot's joints (works before ``connect()``, loading the robot model)."""
        if self._session is not None:
            keys = self._session.keys
        else:
            from uttg_collect.kinematics import load_robot
            from uttg_collect.lerobot_plugin.action_keys import robot_action_keys
            from uttg_collect.lerobot_plugin.teleop_session import resolve_model

            link = self._registry.find(self.config.sim_robot_id)
            names = load_robot(resolve_model(self.config, link)).action_names
            keys = robot_action_keys(names, link, self.config.action_suffix)
        return {key: float for key in keys}

    @property
    def feedback_features(self) -> dict:
        return {}

    @property
    def is_connected(self) -> bool:
        return self._session is not None

    @property
    def is_calibrated(self) -> bool:
        return True

    def connect(self, calibrate: bool = True) -> None:
        if self._session is not None:
            raise DeviceAlreadyConnectedError(f"{self} is already connected")
        from uttg_collect.lerobot_plugin.teleop_session import open_session

        self._session = open_session(self.config, self._registry)

    def calibrate(self) -> None:
        """Nothing to calibrate: an inner leader arm is calibrated through its own config (source.calibrate)."""

    def configure(self) -> None:
        """Nothing to configure."""

    def get_action(self) -> dict[str, float]:
        if self._session is None:
            raise DeviceNotConnectedError(f"{self} is not connected; call connect() first")
        q = self._session.command()
        return {key: float(value) for key, value in zip(self._session.keys, q, strict=True)}

    def send_feedback(self, feedback: dict[str, Any]) -> None:
        """Force feedback is not supported; ignored."""

    def disconnect(self) -> None:
        if self._session is None:
            raise DeviceNotConnectedError(f"{self} is not connected")
        session, self._session = self._session, None
        session.close()
