"""The ``uttg_sim_aloha`` robot: ALOHA transfer-cube (or insertion) in MuJoCo, 14 joints."""

from __future__ import annotations

from uttg_collect.lerobot_plugin.config_uttg_sim_aloha import UttgSimAlohaConfig
from uttg_collect.lerobot_plugin.sim_robot import UttgSimRobot


class UttgSimAloha(UttgSimRobot):
    config_class = UttgSimAlohaConfig
    name = "uttg_sim_aloha"
    robot_model = "aloha"

    @property
    def env_name(self) -> str:
        return f"aloha_{self.config.task}"
