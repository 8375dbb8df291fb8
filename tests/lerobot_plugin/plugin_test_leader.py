"""A fake LeRobot leader arm: readings ``rest + velocity * t + amplitude * sin(2 pi t)``, optional failure."""

from __future__ import annotations

import math
import time

from lerobot.teleoperators.teleoperator import Teleoperator

from tests.lerobot_plugin.config_plugin_test_leader import PluginTestLeaderConfig


class PluginTestLeader(Teleoperator):
    config_class = PluginTestLeaderConfig
    name = "uttg_plugin_test_leader"

    def __init__(self, config: PluginTestLeaderConfig) -> None:
        super().__init__(config)
        self.config = config
        self._t0: float | None = None
        self.reads = 0

    @property
    def action_features(self) -> dict:
        return {key: float for key in self.config.rest}

    @property
    def feedback_features(self) -> dict:
        return {}

    @property
    def is_connected(self) -> bool:
        return self._t0 is not None

    @property
    def is_calibrated(self) -> bool:
        return True

    def connect(self, calibrate: bool = True) -> None:
        self._t0 = time.perf_counter()

    def calibrate(self) -> None:
        pass

    def configure(self) -> None:
        pass

    def get_action(self) -> dict[str, float]:
        assert self._t0 is not None, "not connected"
        t = time.perf_counter() - self._t0
        if self.config.fail_after_s is not None and t > self.config.fail_after_s:
            raise ConnectionError("USB cable pulled")
        self.reads += 1
        offset = self.config.velocity * t + self.config.amplitude * math.sin(2 * math.pi * t)
        return {key: value + offset for key, value in self.config.rest.items()}

    def send_feedback(self, feedback: dict) -> None:
        pass

    def disconnect(self) -> None:
        self._t0 = None
