"""Fixtures of the LeRobot plugin tests: a private sim-robot registry per test, calibration dirs in tmp."""

from __future__ import annotations

import pytest

import uttg_collect.envs  # noqa: F401  (selects MUJOCO_GL=egl on a headless box before MuJoCo loads)
from uttg_collect.lerobot_plugin.registry import SimRobotRegistry


@pytest.fixture
def registry() -> SimRobotRegistry:
    return SimRobotRegistry()


@pytest.fixture
def aloha_robot(registry, tmp_path):
    """A connected camera-less ``uttg_sim_aloha`` (fast: physics only)."""
    from uttg_collect.lerobot_plugin import UttgSimAloha, UttgSimAlohaConfig

    robot = UttgSimAloha(UttgSimAlohaConfig(cameras={}, calibration_dir=tmp_path / "calib"), registry=registry)
    robot.connect()
    yield robot
    if robot.is_connected:
        robot.disconnect()


@pytest.fixture(scope="session")
def aloha_model():
    from uttg_collect.kinematics import load_robot

    return load_robot("aloha")
