"""The ``uttg_sim_franka`` robot: Franka Panda pick-cube in MuJoCo, 7 joints + normalized gripper."""

from __future__ import annotations

from uttg_collect.lerobot_plugin.config_uttg_sim_franka import UttgSimFrankaConfig
from uttg_collect.lerobot_plugin.sim_robot import UttgSimRobot


class UttgSimFranka(UttgSimRobot):
    config_class = UttgSimFrankaConfig
    name = "uttg_sim_franka"
    robot_model = "franka"

    @property
    def env_name(self) -> str:
        return "franka_pick_cube"
