"""Robots from URDF: parameter files, limits, forward kinematics and PlaCo IK."""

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
