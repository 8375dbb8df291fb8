"""MuJoCo scenes (ALOHA, Franka Panda) with joint-position control at any output rate, cameras and task success.

Importing the package selects a headless OpenGL backend (``MUJOCO_GL=egl``) when none is set and no display
exists; it does not import MuJoCo. Build an env by name with :func:`make_env`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from uttg_collect.envs.gl_setup import GL_BACKEND

if TYPE_CHECKING:
    from uttg_collect.envs.sim_env import MujocoTaskEnv

#: env name -> (module, class, fixed keyword arguments)
ENVS: dict[str, tuple[str, str, dict[str, Any]]] = {
    "aloha_transfer_cube": ("uttg_collect.envs.aloha", "AlohaEnv", {"task": "transfer_cube"}),
    "aloha_insertion": ("uttg_collect.envs.aloha", "AlohaEnv", {"task": "insertion"}),
    "franka_pick_cube": ("uttg_collect.envs.franka", "FrankaEnv", {}),
}


def make_env(name: str, **kwargs: Any) -> MujocoTaskEnv:
    """Create the env registered as ``name`` (see :data:`ENVS`); keyword arguments go to its constructor."""
    if name not in ENVS:
        raise ValueError(f"unknown env {name!r}; choose one of {sorted(ENVS)}")
    module, cls, fixed = ENVS[name]
    env: MujocoTaskEnv = getattr(importlib.import_module(module), cls)(**fixed, **kwargs)
    return env


__all__ = ["ENVS", "GL_BACKEND", "make_env"]
