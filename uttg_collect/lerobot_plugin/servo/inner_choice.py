"""The draccus choice type of ``--robot.inner``: every registered LeRobot robot except ``uttg_servo`` itself
(why a filtered view: :mod:`uttg_collect.lerobot_plugin.registry_choice`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from lerobot.robots.config import RobotConfig

from uttg_collect.lerobot_plugin.registry_choice import RegistryChoice


def _is_servo(config_class: Any) -> bool:
    from uttg_collect.lerobot_plugin.servo.config_uttg_servo import UttgServoConfig

    return isinstance(config_class, type) and issubclass(config_class, UttgServoConfig)


@dataclass
class InnerRobotChoice(RegistryChoice):
    """Every registered LeRobot robot except ``uttg_servo`` itself."""

    _what: ClassVar[str] = "robot that can run inside uttg_servo"

    @classmethod
    def _registry(cls) -> dict[str, Any]:
        return dict(RobotConfig.get_known_choices())

    @classmethod
    def _excluded(cls, config_class: Any) -> bool:
        return _is_servo(config_class)
