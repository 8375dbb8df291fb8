"""``--robot.type=uttg_sim_franka``: the Franka Panda pick-cube MuJoCo scene as a LeRobot robot."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.cameras.configs import CameraConfig
from lerobot.robots.config import RobotConfig

from uttg_collect.lerobot_plugin.config_sim_robot import UttgSimRobotConfig
from uttg_collect.lerobot_plugin.config_uttg_mujoco import UttgMujocoCameraConfig


def _franka_cameras() -> dict[str, CameraConfig]:
    """The cameras and image size of the robot file's ``defaults:`` block (read when a config is made: the
    plugin scan imports this module and must stay light)."""
    from uttg_collect.kinematics.robot_defaults import load_robot_defaults

    defaults = load_robot_defaults("franka")
    return {name: UttgMujocoCameraConfig(width=defaults.width, height=defaults.height) for name in defaults.cameras}


@RobotConfig.register_subclass("uttg_sim_franka")
@dataclass(kw_only=True)
class UttgSimFrankaConfig(UttgSimRobotConfig):
    cameras: dict[str, CameraConfig] = field(default_factory=_franka_cameras)
