"""Discovery by LeRobot's plugin scan, and an import that stays cheap (no MuJoCo, PlaCo, pinocchio, GL)."""

from __future__ import annotations

import json
import subprocess
import sys

PROBE = r"""
import json, sys
from importlib.metadata import distributions
from lerobot.utils.import_utils import register_third_party_plugins
from lerobot.teleoperators.config import TeleoperatorConfig
from lerobot.robots.config import RobotConfig
from lerobot.cameras.configs import CameraConfig
names = [d.metadata["Name"] for d in distributions() if d.metadata["Name"].startswith("lerobot_")]
register_third_party_plugins()
heavy = [m for m in ("mujoco", "placo", "pinocchio", "OpenGL", "uttg_collect.envs") if m in sys.modules]
print(json.dumps({"dists": names, "heavy": heavy,
                  "teleops": sorted(c for c in TeleoperatorConfig.get_known_choices() if c.startswith("uttg")),
                  "robots": sorted(c for c in RobotConfig.get_known_choices() if c.startswith("uttg")),
                  "cameras": sorted(c for c in CameraConfig.get_known_choices() if c.startswith("uttg"))}))
"""


def test_lerobot_scan_registers_the_plugin_without_heavy_imports():
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=120, check=True)
    found = json.loads(out.stdout.strip().splitlines()[-1])
    assert "lerobot_teleoperator_uttg" in found["dists"]  # underscores kept: LeRobot matches the prefix
    assert found["teleops"] == ["uttg"]
    assert found["robots"] == ["uttg_servo", "uttg_sim_aloha", "uttg_sim_franka"]
    assert found["cameras"] == ["uttg_mujoco"]
    assert found["heavy"] == []


def test_factories_find_the_device_classes(tmp_path):
    from lerobot.robots import make_robot_from_config
    from lerobot.teleoperators import make_teleoperator_from_config

    from uttg_collect.lerobot_plugin import Uttg, UttgConfig, UttgSimFranka, UttgSimFrankaConfig

    robot = make_robot_from_config(UttgSimFrankaConfig(id="factory-test", cameras={}, calibration_dir=tmp_path))
    teleop = make_teleoperator_from_config(UttgConfig(calibration_dir=tmp_path))
    assert isinstance(robot, UttgSimFranka) and isinstance(teleop, Uttg)
    assert robot.robot_type == "uttg_sim_franka"
