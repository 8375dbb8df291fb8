"""LeRobot plugin: ``--teleop.type=uttg``, the simulated robots ``uttg_sim_aloha`` / ``uttg_sim_franka``, and
``--robot.type=uttg_servo`` (UTTG in front of any LeRobot robot, :mod:`.servo`).

Discovery: LeRobot's CLIs import every installed distribution named ``lerobot_teleoperator_*``; this
project's distribution is ``lerobot_teleoperator_uttg``, whose shim module of that name imports this package.
Importing it registers the config choices ``uttg`` (teleoperator), ``uttg_sim_aloha`` / ``uttg_sim_franka``
/ ``uttg_servo`` (robots) and ``uttg_mujoco`` (camera), and re-exports the device classes here, where LeRobot's factory looks
for ``<ConfigName minus "Config">`` in the config's parent package. It stays cheap: no MuJoCo, PlaCo or GL
until a robot or teleoperator connects.

The link between a sim robot and the teleoperator is the documented registry in :mod:`.registry`.
"""

from uttg_collect.lerobot_plugin.config_uttg import UttgConfig
from uttg_collect.lerobot_plugin.config_uttg_mujoco import UttgMujocoCameraConfig
from uttg_collect.lerobot_plugin.config_uttg_sim_aloha import UttgSimAlohaConfig
from uttg_collect.lerobot_plugin.config_uttg_sim_franka import UttgSimFrankaConfig
from uttg_collect.lerobot_plugin.registry import SIM_ROBOTS, SceneSnapshot, SimLink, SimRobotRegistry
from uttg_collect.lerobot_plugin.servo import UttgServo, UttgServoConfig
from uttg_collect.lerobot_plugin.uttg import Uttg
from uttg_collect.lerobot_plugin.uttg_sim_aloha import UttgSimAloha
from uttg_collect.lerobot_plugin.uttg_sim_franka import UttgSimFranka

__all__ = [
    "SIM_ROBOTS",
    "SceneSnapshot",
    "SimLink",
    "SimRobotRegistry",
    "Uttg",
    "UttgConfig",
    "UttgMujocoCameraConfig",
    "UttgServo",
    "UttgServoConfig",
    "UttgSimAloha",
    "UttgSimAlohaConfig",
    "UttgSimFranka",
    "UttgSimFrankaConfig",
]
