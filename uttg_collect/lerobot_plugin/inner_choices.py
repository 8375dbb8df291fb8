"""The draccus choice types of ``--teleop.source`` and ``--teleop.source.teleop``.

Why not plain ``SourceConfig`` / ``TeleoperatorConfig``: draccus builds the argument parser for every choice
of every nested choice field up front. ``uttg`` is itself a ``TeleoperatorConfig`` choice whose leader source
holds a ``TeleoperatorConfig``, so with the plain types the parser would nest ``uttg`` inside ``uttg`` without
end (RecursionError in every LeRobot CLI). These views offer the same choices with that loop cut:

- :class:`TeleopSourceChoice`: ``uttg-record``'s sources (scripted, replay, pose_stream, leader, and any
  registered later), the leader being :class:`InnerLeaderSourceConfig`;
- :class:`InnerTeleoperatorChoice`: every registered LeRobot teleoperator except ``uttg`` itself.

Both are looked up when the parser is built, so teleoperators registered by other plugins are included.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lerobot.teleoperators.config import TeleoperatorConfig

from uttg_collect.sources.configs import LeaderSourceConfig, SourceConfig


def _is_uttg(config_class: type) -> bool:
    from uttg_collect.lerobot_plugin.config_uttg import UttgConfig

    return isinstance(config_class, type) and issubclass(config_class, UttgConfig)


@dataclass
class InnerTeleoperatorChoice:
    """Draccus choice type (structural ``ChoiceType``): LeRobot's teleoperators minus ``uttg``.

    A (field-less) dataclass because draccus only expands ``X | None`` fields whose ``X`` is one.
    """

    @classmethod
    def get_known_choices(cls) -> dict[str, Any]:
        return {name: c for name, c in TeleoperatorConfig.get_known_choices().items() if not _is_uttg(c)}

    @classmethod
    def get_choice_class(cls, name: str) -> Any:
        return cls.get_known_choices()[name]  # KeyError: draccus reports the unknown choice

    @classmethod
    def get_choice_name(cls, subcls: type) -> str:
        for name, choice in cls.get_known_choices().items():
            if choice is subcls:
                return name
        raise ValueError(f"{subcls} is not a teleoperator that can run inside uttg")

    @classmethod
    def default_choice_name(cls) -> str | None:
        return None


@dataclass
class InnerLeaderSourceConfig(LeaderSourceConfig):
    """The leader source with its inner teleoperator drawn from :class:`InnerTeleoperatorChoice`."""

    teleop: InnerTeleoperatorChoice | None = None

    @classmethod
    def get_choice_name(cls, subcls: type) -> str:
        if subcls is InnerLeaderSourceConfig:
            return "leader"
        return SourceConfig.get_choice_name(subcls)


@dataclass
class TeleopSourceChoice:
    """Draccus choice type (structural ``ChoiceType``) of ``--teleop.source``."""

    @classmethod
    def get_known_choices(cls) -> dict[str, Any]:
        return {**SourceConfig.get_known_choices(), "leader": InnerLeaderSourceConfig}

    @classmethod
    def get_choice_class(cls, name: str) -> Any:
        return cls.get_known_choices()[name]

    @classmethod
    def get_choice_name(cls, subcls: type) -> str:
        for name, choice in cls.get_known_choices().items():
            if choice is subcls:
                return name
        if issubclass(subcls, LeaderSourceConfig):
            return "leader"
        raise ValueError(f"{subcls} is not an input source")

    @classmethod
    def default_choice_name(cls) -> str | None:
        return None
