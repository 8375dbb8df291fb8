"""``--robot.type=uttg_sim_aloha``: the bimanual ALOHA MuJoCo scene (gym-aloha's) as a LeRobot robot."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.cameras.configs import CameraConfig
from lerobot.robots.config import RobotConfig

from uttg_collect.lerobot_plugin.config_sim_robot import UttgSimRobotConfig
from uttg_collect.lerobot_plugin.config_uttg_mujoco import UttgMujocoCameraConfig


def _aloha_cameras() -> dict[str, CameraConfig]:
    """The cameras and image size of the robot file's ``defaults:`` block (read when a config is made: the
    plugin scan imports this module and must stay light)."""
    from uttg_collect.kinematics.robot_defaults import load_robot_defaults

    defaults = load_robot_defaults("aloha")
    return {name: UttgMujocoCameraConfig(width=defaults.width, height=defaults.height) for name in defaults.cameras}


@RobotConfig.register_subclass("uttg_sim_aloha")
@dataclass(kw_only=True)
class UttgSimAlohaConfig(UttgSimRobotConfig):
    #: transfer_cube (the scripted operator solves it) or insertion
    task: str = "transfer_cube"
    cameras: dict[str, CameraConfig] = field(default_factory=_aloha_cameras)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.task not in ("transfer_cube", "insertion"):
            raise ValueError(f"--robot.task must be transfer_cube or insertion, got {self.task!r}")
