"""The draccus choice type of ``--robot.inner``: every registered LeRobot robot except ``uttg_servo`` itself.

Why not plain ``RobotConfig``: draccus builds the parser for every choice of a nested choice field up front,
and ``uttg_servo`` is itself a ``RobotConfig`` choice whose ``inner`` is one, so the parser would nest the
servo inside the servo without end (RecursionError in every LeRobot CLI). Looked up when the parser is
built, so robots registered by other plugins are included.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lerobot.robots.config import RobotConfig


def _is_servo(config_class: Any) -> bool:
    from uttg_collect.lerobot_plugin.servo.config_uttg_servo import UttgServoConfig

    return isinstance(config_class, type) and issubclass(config_class, UttgServoConfig)


@dataclass
class InnerRobotChoice:
    """Draccus choice type (structural ``ChoiceType``); a field-less dataclass so that draccus expands
    ``InnerRobotChoice | None``."""

    @classmethod
    def get_known_choices(cls) -> dict[str, Any]:
        return {name: c for name, c in RobotConfig.get_known_choices().items() if not _is_servo(c)}

    @classmethod
    def get_choice_class(cls, name: str) -> Any:
        return cls.get_known_choices()[name]  # KeyError: draccus reports the unknown choice

    @classmethod
    def get_choice_name(cls, subcls: type) -> str:
        for name, choice in cls.get_known_choices().items():
            if choice is subcls:
                return name
        raise ValueError(f"{subcls} is not a robot that can run inside uttg_servo")

    @classmethod
    def default_choice_name(cls) -> str | None:
        return None
