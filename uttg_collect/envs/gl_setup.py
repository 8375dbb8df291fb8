"""Choose MuJoCo's OpenGL backend before ``mujoco`` is imported.

MuJoCo reads ``MUJOCO_GL`` once, at ``import mujoco``; its default (GLFW) needs a display. On a headless Linux
box we select EGL, unless the user chose a backend already. This module imports nothing heavy so that the
envs package can run it first.
"""

from __future__ import annotations

import ctypes.util
import logging
import os
import sys

logger = logging.getLogger(__name__)

#: headless backends in order of preference, with the shared library each one loads
HEADLESS_BACKENDS = (("egl", "EGL"), ("osmesa", "OSMesa"))
#: MuJoCo's value for "no rendering": physics still works, ``mujoco.Renderer`` does not exist
DISABLED = "disable"


def configure_gl_backend() -> str | None:
    """Set ``MUJOCO_GL`` when unset and no display exists; returns the backend in force (None = MuJoCo's default).

    EGL is chosen when ``libEGL`` is present, else OSMesa; with neither, rendering is disabled so that
    physics-only use still imports (creating a renderer then raises :class:`RenderingUnavailableError`).
    """
    chosen = os.environ.get("MUJOCO_GL")
    if chosen:
        return chosen
    has_display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if sys.platform.startswith("linux") and not has_display:
        if "mujoco" in sys.modules:
            logger.warning(
                "mujoco was imported before uttg_collect.envs with MUJOCO_GL unset and no display: rendering "
                "will probably fail; set MUJOCO_GL=egl in the environment"
            )
            return None
        backend = next((name for name, lib in HEADLESS_BACKENDS if ctypes.util.find_library(lib)), DISABLED)
        if backend == DISABLED:
            logger.warning("no libEGL or libOSMesa found: MuJoCo rendering is disabled (physics works)")
        os.environ["MUJOCO_GL"] = backend
        return backend
    return None


GL_BACKEND = configure_gl_backend()
