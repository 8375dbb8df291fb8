"""Offscreen camera rendering: one reusable ``mujoco.Renderer`` per camera, closed cleanly.

Importing the envs package selects a headless GL backend first (see :mod:`gl_setup`). Shadows, reflections
and multisampling cost 4-10x per frame on a CPU (llvmpipe) and are off unless asked for. Every live rig is
closed at interpreter exit before MuJoCo terminates the EGL display, so a forgotten ``close()`` does not print
EGL errors.
"""

from __future__ import annotations

import atexit
import logging
import os
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

# ``uttg_collect/envs/__init__.py`` ran gl_setup (MUJOCO_GL) before this module, hence before ``import mujoco``.
import mujoco
import numpy as np

from uttg_collect.envs.errors import RenderingUnavailableError, UnknownCameraError
from uttg_collect.envs.gl_setup import GL_BACKEND

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class RenderConfig:
    """Image size and the expensive effects, all off by default.

    On a CPU (llvmpipe) a 640x480 ALOHA frame takes ~12 ms plain, ~50 ms with 4x multisampling (the
    models' default) and over 100 ms with shadows and reflections.
    """

    width: int = 640
    height: int = 480
    shadows: bool = False
    reflections: bool = False
    #: MSAA samples of the offscreen buffer (anti-aliasing); 0 = off
    multisamples: int = 0
    #: geom groups to draw (None = MuJoCo's default 0, 1, 2); e.g. (0, 1, 3) draws the Panda's coarse
    #: collision meshes instead of its ~200k-triangle visual ones (~2.5x faster)
    geom_groups: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height}")
        if self.multisamples < 0:
            raise ValueError(f"multisamples must be >= 0, got {self.multisamples}")
        if self.geom_groups is not None and any(not 0 <= g < mujoco.mjNGROUP for g in self.geom_groups):
            raise ValueError(f"geom groups must be in 0..{mujoco.mjNGROUP - 1}, got {self.geom_groups}")

    def scene_option(self) -> mujoco.MjvOption:
        option = mujoco.MjvOption()
        if self.geom_groups is not None:
            option.geomgroup[:] = [int(g in self.geom_groups) for g in range(mujoco.mjNGROUP)]
        return option


def _no_backend_message(err: BaseException) -> str:
    backend = os.environ.get("MUJOCO_GL", GL_BACKEND or "<unset>")
    return (
        f"cannot create an offscreen OpenGL context (MUJOCO_GL={backend}: {type(err).__name__}: {err}). "
        "On a headless Linux box install EGL (`apt-get install libegl1`) and set MUJOCO_GL=egl before starting "
        "Python, or OSMesa (`apt-get install libosmesa6`, MUJOCO_GL=osmesa); or run without cameras."
    )


class CameraRig:
    """Renderers for a fixed set of cameras of one model; ``render(data)`` returns ``{name: (H, W, 3) uint8}``."""

    def __init__(self, model: mujoco.MjModel, cameras: Sequence[str], config: RenderConfig | None = None) -> None:
        self.config = config or RenderConfig()
        names = [model.camera(i).name for i in range(model.ncam)]
        unknown = [c for c in cameras if c not in names]
        if unknown:
            raise UnknownCameraError(f"unknown camera(s) {unknown}; this scene has {names}")
        if not hasattr(mujoco, "Renderer"):
            raise RenderingUnavailableError(_no_backend_message(RuntimeError("rendering disabled")))
        # The offscreen framebuffer must be at least as large as the images; its MSAA is fixed at creation.
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.config.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.config.height)
        model.vis.quality.offsamples = self.config.multisamples
        self._option = self.config.scene_option()
        self._renderers: dict[str, mujoco.Renderer] = {}
        try:
            for name in cameras:
                renderer = mujoco.Renderer(model, self.config.height, self.config.width)
                self._renderers[name] = renderer
                renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(self.config.shadows)
                renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = int(self.config.reflections)
        except Exception as err:  # MuJoCo/PyOpenGL raise assorted types (FatalError, AttributeError, GLError)
            self.close()
            raise RenderingUnavailableError(_no_backend_message(err)) from err
        _LIVE_RIGS.add(self)
        _register_exit_hook()

    @property
    def cameras(self) -> tuple[str, ...]:
        return tuple(self._renderers)

    @property
    def closed(self) -> bool:
        return not self._renderers

    def render(self, data: mujoco.MjData, cameras: Sequence[str] | None = None) -> dict[str, np.ndarray]:
        """Render the current state of ``data`` (kinematics must be up to date) from each camera."""
        if self.closed:
            raise RuntimeError("CameraRig is closed")
        images = {}
        for name in self.cameras if cameras is None else cameras:
            renderer = self._renderers.get(name)
            if renderer is None:
                raise UnknownCameraError(f"camera {name!r} was not requested at construction; have {self.cameras}")
            renderer.update_scene(data, camera=name, scene_option=self._option)
            images[name] = renderer.render()
        return images

    def close(self) -> None:
        """Free every GL context; safe to call twice."""
        renderers, self._renderers = self._renderers, {}
        for renderer in renderers.values():
            try:
                renderer.close()
            except Exception:  # a failing free at shutdown must not hide the real error
                logger.debug("renderer close failed", exc_info=True)
        _LIVE_RIGS.discard(self)

    def __enter__(self) -> CameraRig:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def resolve_cameras(cameras: Sequence[str] | Mapping[str, object] | None) -> tuple[str, ...]:
    """Accept ``None``, a list of names, or a mapping whose keys are names."""
    if cameras is None:
        return ()
    if isinstance(cameras, str):
        return (cameras,)
    return tuple(cameras)


_LIVE_RIGS: weakref.WeakSet[CameraRig] = weakref.WeakSet()
_EXIT_HOOK_REGISTERED = False


def _close_live_rigs() -> None:
    for rig in list(_LIVE_RIGS):
        rig.close()


def _register_exit_hook() -> None:
    # MuJoCo's EGL backend registers ``eglTerminate`` at exit when it creates its first context; registering
    # after that (atexit is LIFO) frees our contexts while the display still exists.
    global _EXIT_HOOK_REGISTERED
    if not _EXIT_HOOK_REGISTERED:
        atexit.register(_close_live_rigs)
        _EXIT_HOOK_REGISTERED = True
