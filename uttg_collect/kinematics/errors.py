"""Exceptions of the kinematics layer: each names the file, the element and what to change."""

from __future__ import annotations

from uttg_collect.errors import UttgError


class KinematicsError(UttgError):
    """Base class of every error raised by ``uttg_collect.kinematics``."""


class UrdfError(KinematicsError, ValueError):
    """A URDF that cannot be used: does not parse, lacks a frame, or has a joint without limits."""


class UrdfParseError(UrdfError):
    """The URDF file is missing or is not valid URDF XML."""


class UrdfFrameError(UrdfError):
    """A frame (link) named in a parameter file or on the command line is not in the URDF."""


class UrdfLimitError(UrdfError):
    """A movable joint has no usable position or velocity limit (or is continuous)."""


class PackagePathError(UrdfError):
    """A ``package://NAME/...`` reference could not be resolved to an installed directory."""


class RobotConfigError(KinematicsError, ValueError):
    """A robot parameter file that is missing, malformed, or disagrees with its URDF."""


class InvalidPoseError(KinematicsError, ValueError):
    """A pose target that is not a finite 4x4 homogeneous transform with an orthonormal rotation.

    Raised per sample; the IK solver state is left unchanged so the caller can count it and go on.
    """
