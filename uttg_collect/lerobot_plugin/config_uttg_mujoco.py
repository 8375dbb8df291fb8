"""``--robot.cameras.<key>.type=uttg_mujoco``: a camera of the simulated scene, rendered by the sim robot.

LeRobot's camera factory is never asked to build these (the sim robot renders them with MuJoCo itself); the
config exists so that the stock ``--robot.cameras='{top: {type: uttg_mujoco, width: 128, height: 96}}'``
syntax and ``RobotConfig``'s width/height/fps check work unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.cameras.configs import CameraConfig


@CameraConfig.register_subclass("uttg_mujoco")
@dataclass(kw_only=True)
class UttgMujocoCameraConfig(CameraConfig):
    #: MuJoCo camera name in the scene; default: the camera's key in ``--robot.cameras``
    camera_name: str | None = None
    fps: int | None = 30
    width: int | None = 640
    height: int | None = 480
    #: MuJoCo geom groups to draw (e.g. [0, 1, 3]: the Panda's coarse meshes, ~2.5x faster); None = default
    geom_groups: list[int] | None = None
