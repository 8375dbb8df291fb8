"""Exceptions raised by the simulated environments, each with a message that says what to do."""

from __future__ import annotations

from uttg_collect.errors import UttgError


class EnvError(UttgError):
    """Base class of every error raised by :mod:`uttg_collect.envs`."""


class InvalidActionError(EnvError, ValueError):
    """An action that cannot be sent to the simulation (wrong length, NaN/inf). The sim was not touched."""


class SceneAssetError(EnvError, FileNotFoundError):
    """A scene file (MJCF, mesh, URDF) that is not installed; the message names the package to install."""


class RenderingUnavailableError(EnvError, RuntimeError):
    """No OpenGL backend could create an offscreen context (headless box without EGL/OSMesa)."""


class UnknownCameraError(EnvError, ValueError):
    """A camera name the scene does not have."""


class EpisodeEndedError(EnvError, RuntimeError):
    """The episode ended (unstable simulation); call ``reset()`` before stepping again."""


class InvalidSceneError(EnvError, ValueError):
    """An initial object pose or scene option that cannot be used (wrong shape, NaN, zero quaternion)."""
