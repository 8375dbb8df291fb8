"""Config of the fake LeRobot leader arm of the plugin tests (device in ``plugin_test_leader``: LeRobot's
factory maps ``config_plugin_test_leader`` to it, as for any third-party teleoperator)."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.teleoperators.config import TeleoperatorConfig


@TeleoperatorConfig.register_subclass("uttg_plugin_test_leader")
@dataclass(kw_only=True)
class PluginTestLeaderConfig(TeleoperatorConfig):
    #: reading key -> value at t = 0
    rest: dict[str, float] = field(default_factory=dict)
    velocity: float = 0.0
    amplitude: float = 0.0
    #: raise ConnectionError on every read after this many seconds (None = never)
    fail_after_s: float | None = None
