"""The packaged robots expose the layout the rest of the product relies on."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from uttg_collect.kinematics import RobotConfig, load_robot

ARM = ["waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate"]


def test_aloha_action_layout_is_gym_aloha(aloha: RobotConfig) -> None:
    expected = [f"left_{a}" for a in ARM] + ["left_gripper"] + [f"right_{a}" for a in ARM] + ["right_gripper"]
    assert list(aloha.action_names) == expected
    assert aloha.gripper_indices == (6, 13)
    assert aloha.arm_indices == (0, 1, 2, 3, 4, 5, 7, 8, 9, 10, 11, 12)
    assert [e.name for e in aloha.end_effectors] == ["left", "right"]
    assert aloha.end_effectors[0].action_indices == (0, 1, 2, 3, 4, 5)
    assert aloha.end_effectors[1].action_indices == (7, 8, 9, 10, 11, 12)
    assert aloha.home_action[:6] == pytest.approx([0, -0.96, 1.16, 0, -0.3, 0])


def test_aloha_action_limits(aloha: RobotConfig) -> None:
    lim = aloha.action_limits()
    assert lim.names == aloha.action_names
    assert lim.lower[[6, 13]] == pytest.approx([0, 0]) and lim.upper[[6, 13]] == pytest.approx([1, 1])
    assert lim.velocity[0] == pytest.approx(math.pi)
    assert lim.upper[1] == pytest.approx(1.25664)  # shoulder, as in the MJCF
    assert np.all(np.isfinite(lim.acceleration)) and np.all(np.isfinite(lim.jerk))
    src = aloha.joints[0].acceleration.source
    assert src.startswith("project-chosen")


def test_aloha_gripper_normalization_matches_gym_aloha(aloha: RobotConfig) -> None:
    action = aloha.home_action.copy()
    action[6], action[13] = 0.5, 1.0
    q = aloha.action_to_joints(action)
    names = aloha.joint_names
    left = q[names.index("vx300s_left/left_finger")]
    assert left == pytest.approx(0.01844 + 0.5 * (0.058 - 0.01844))
    assert q[names.index("vx300s_left/right_finger")] == pytest.approx(-left)
    assert q[names.index("vx300s_right/left_finger")] == pytest.approx(0.057)  # 0.058 clipped to the URDF range
    back = aloha.joints_to_action(q)
    assert back[6] == pytest.approx(0.5)
    assert back[:6] == pytest.approx(action[:6])


def test_franka_limits_are_franka_published(franka: RobotConfig) -> None:
    lim = franka.action_limits()
    assert franka.action_dim == 8 and franka.gripper_indices == (7,)
    assert lim.velocity[:7] == pytest.approx([2.175] * 4 + [2.61] * 3)
    assert lim.acceleration[:7] == pytest.approx([15, 7.5, 10, 12.5, 15, 20, 20])
    assert lim.jerk[:7] == pytest.approx([7500, 3750, 5000, 6250, 7500, 10000, 10000])
    assert all(j.jerk.source.startswith("franka-fci") for j in franka.joints[:7])
    q = franka.action_to_joints(np.r_[franka.home_action[:7], 0.25])
    assert q[7:] == pytest.approx([0.01, 0.01])  # normalized 0..1 <-> finger 0..0.04 m


def test_factors_scale_action_limits(edited_config) -> None:
    path = edited_config("franka", lambda d: d.update(max_vel_factor=0.5, max_acc_factor=0.25, max_jerk_factor=0.1))
    robot = load_robot(path)
    raw, scaled = robot.action_limits(apply_factors=False), robot.action_limits()
    assert scaled.velocity == pytest.approx(raw.velocity * 0.5)
    assert scaled.acceleration == pytest.approx(raw.acceleration * 0.25)
    assert scaled.jerk == pytest.approx(raw.jerk * 0.1)
    assert scaled.upper == pytest.approx(raw.upper)


def test_franka_urdf_path_resolves_package_uris(franka: RobotConfig) -> None:
    path = franka.urdf_path()
    text = path.read_text()
    assert "package://" not in text
    meshes = [line.split('filename="')[1].split('"')[0] for line in text.splitlines() if 'filename="' in line]
    assert meshes and all(os.path.exists(m) for m in meshes)


def test_aloha_urdf_path_resolves_gym_aloha_meshes(aloha: RobotConfig) -> None:
    text = aloha.urdf_path().read_text()
    assert "package://" not in text and "vx300s_2_shoulder.stl" in text


def test_batch_conversion_round_trip(aloha: RobotConfig) -> None:
    rng = np.random.default_rng(0)
    lim = aloha.action_limits()
    actions = rng.uniform(lim.lower, lim.upper, size=(20, 14))
    actions[:, [6, 13]] = rng.uniform(0.1, 0.9, size=(20, 2))  # inside the clipped finger range
    q = aloha.action_to_joints(actions)
    assert q.shape == (20, 16)
    assert aloha.joints_to_action(q) == pytest.approx(actions)


def test_load_by_name_and_by_path_agree(aloha: RobotConfig) -> None:
    again = load_robot(aloha.source_path)
    assert again.action_names == aloha.action_names
    assert again.home_action == pytest.approx(aloha.home_action)


def test_repo_configs_are_the_packaged_files(aloha: RobotConfig) -> None:
    """configs/robots/{aloha,franka}.yaml are links to the packaged files: one source of truth."""
    repo = Path(__file__).resolve().parents[2] / "configs" / "robots"
    for name in ("aloha", "franka"):
        assert (repo / f"{name}.yaml").resolve() == load_robot(name).source_path.resolve()
