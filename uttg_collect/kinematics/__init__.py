"""Robots from URDF: parameter files, limits, forward kinematics and PlaCo IK.

- ``robot_config``: ``load_robot(name_or_path) -> RobotConfig`` (action layout, limits, EEs, home, URDF)
- ``urdf_info``: joints/limits/frames read from a URDF; ``package_paths``: ``package://`` without ROS
- ``param_file``: parameter-file generation (``uttg-config generate``)
- ``fk.ForwardKinematics``, ``ik.PoseIK``, ``pose_stream.solve_pose_stream`` (import them from their modules;
  ``ik`` pulls in PlaCo)
"""

from uttg_collect.kinematics.errors import (
    InvalidPoseError,
    KinematicsError,
    PackagePathError,
    RobotConfigError,
    UrdfError,
    UrdfFrameError,
    UrdfLimitError,
    UrdfParseError,
)
from uttg_collect.kinematics.robot_config import RobotConfig, available_robots, load_robot

__all__ = [
    "InvalidPoseError",
    "KinematicsError",
    "PackagePathError",
    "RobotConfig",
    "RobotConfigError",
    "UrdfError",
    "UrdfFrameError",
    "UrdfLimitError",
    "UrdfParseError",
    "available_robots",
    "load_robot",
]
