"""Shared fixtures: the packaged robots, IK solvers, and a helper to write edited parameter files."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import pytest
import yaml

from uttg_collect.kinematics import RobotConfig, load_robot
from uttg_collect.kinematics.ik import PoseIK


@pytest.fixture(scope="session")
def aloha() -> RobotConfig:
    return load_robot("aloha")


@pytest.fixture(scope="session")
def franka() -> RobotConfig:
    return load_robot("franka")


@pytest.fixture()
def aloha_ik(aloha: RobotConfig) -> PoseIK:
    return PoseIK(aloha, dt=0.04)


@pytest.fixture()
def franka_ik(franka: RobotConfig) -> PoseIK:
    return PoseIK(franka, dt=0.04)


@pytest.fixture()
def edited_config(tmp_path: Path) -> Callable[[str, Callable[[dict[str, Any]], None]], Path]:
    """Copy a packaged parameter file to ``tmp_path`` (URDF made absolute), apply ``edit`` to its dict."""

    def make(name: str, edit: Callable[[dict[str, Any]], None]) -> Path:
        robot = load_robot(name)
        data = yaml.safe_load(robot.source_path.read_text(encoding="utf-8"))
        data["urdf"] = str(robot.urdf_source())
        edit(data)
        out = tmp_path / f"{name}_edited.yaml"
        out.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
        return out

    return make
