"""Shared fixtures; importing the envs package first selects the headless GL backend before MuJoCo loads."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

import uttg_collect.envs  # noqa: F401  (MUJOCO_GL before any ``import mujoco``)

sys.path.insert(0, str(Path(__file__).parent))  # the scripted-motion helpers next to the tests


@pytest.fixture
def aloha():
    from uttg_collect.envs.aloha import AlohaEnv

    with AlohaEnv("transfer_cube") as env:
        yield env


@pytest.fixture
def franka():
    from uttg_collect.envs.franka import FrankaEnv

    with FrankaEnv() as env:
        yield env
