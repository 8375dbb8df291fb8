"""A fake LeRobot leader arm, registered like any third-party teleoperator (config ``FakeLeaderConfig`` in a
module named after the device, so LeRobot's ``make_teleoperator_from_config`` finds ``FakeLeader``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from lerobot.teleoperators.config import TeleoperatorConfig
from lerobot.teleoperators.teleoperator import Teleoperator


@TeleoperatorConfig.register_subclass("uttg_test_fake_leader")
@dataclass
class FakeLeaderConfig(TeleoperatorConfig):
    port: str = "/dev/fake-leader0"
    #: reading key -> value at rest; each reading adds amplitude * sin(2 pi f n / 100) to every key
    rest: dict[str, float] = field(default_factory=dict)
    amplitude: float = 0.0
    fail_connect: bool = False
    #: raise on every read after this many (None = never)
    fail_after: int | None = None


class FakeLeader(Teleoperator):
    config_class = FakeLeaderConfig
    name = "uttg_test_fake_leader"

    def __init__(self, config: FakeLeaderConfig) -> None:
        super().__init__(config)
        self.config = config
        self._connected = False
        self.reads = 0

    @property
    def action_features(self) -> dict:
        return {key: float for key in self.config.rest}

    @property
    def feedback_features(self) -> dict:
        return {}

    @property
    def is_connected(self) -> bool:
        return self._connected

    @property
    def is_calibrated(self) -> bool:
        return True

    def connect(self, calibrate: bool = True) -> None:
        if self.config.fail_connect:
            raise ConnectionError(f"could not open port {self.config.port}")
        self._connected = True

    def calibrate(self) -> None:
        pass

    def configure(self) -> None:
        pass

    def get_action(self) -> dict[str, float]:
        self.reads += 1
        if self.config.fail_after is not None and self.reads > self.config.fail_after:
            raise ConnectionError("device unplugged")
        wave = self.config.amplitude * math.sin(2 * math.pi * self.reads / 100.0)
        return {key: value + wave for key, value in self.config.rest.items()}

    def send_feedback(self, feedback: dict) -> None:
        pass

    def disconnect(self) -> None:
        self._connected = False
