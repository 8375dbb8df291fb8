"""Errors of the LeRobot plugin; each message says which flag to change."""

from __future__ import annotations

from uttg_collect.errors import UttgError


class UttgPluginError(UttgError, RuntimeError):
    """Base class of the plugin's errors."""


class PluginConfigError(UttgPluginError, ValueError):
    """A ``--teleop.*`` / ``--robot.*`` combination that cannot work."""


class KeyMismatchError(PluginConfigError):
    """The inner teleoperator's joints are not the robot's action keys (both lists are in the message)."""


class SimRobotNotFoundError(PluginConfigError):
    """A source that needs a running uttg sim robot, and none with that id exists."""


class SimRobotIdInUseError(UttgPluginError):
    """Two connected uttg sim robots with the same ``--robot.id`` in one process."""


class NoCommandError(UttgPluginError, TimeoutError):
    """``get_action()`` was called before the source delivered anything to start from."""
