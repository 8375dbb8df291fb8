"""The generated ALOHA URDF reproduces gym-aloha's MJCF kinematics (the sim the project drives)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import mujoco
import numpy as np
import pytest

from uttg_collect.kinematics import RobotConfig
from uttg_collect.kinematics.fk import ForwardKinematics

ASSETS = Path(next(iter(importlib.util.find_spec("gym_aloha").submodule_search_locations))) / "assets"


@pytest.fixture(scope="module")
def mjcf() -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_path(str(ASSETS / "bimanual_viperx_transfer_cube.xml"))
    return model, mujoco.MjData(model)


def test_urdf_joints_are_the_mjcf_joints_in_qpos_order(aloha: RobotConfig, mjcf) -> None:
    model, _ = mjcf
    mj_names = [model.joint(i).name for i in range(16)]
    assert list(aloha.joint_names) == mj_names
    for k, j in enumerate(aloha.joints):
        assert (j.lower, j.upper) == pytest.approx(tuple(model.jnt_range[k]), abs=1e-9)


def test_fk_matches_mjcf_at_100_random_configurations(aloha: RobotConfig, mjcf) -> None:
    model, data = mjcf
    fk = ForwardKinematics(aloha)
    lim = aloha.joint_limits(apply_factors=False)
    rng = np.random.default_rng(1234)
    frames = {ee.name: model.body(ee.frame).id for ee in aloha.end_effectors}
    sites = {"left": model.site("cali_left_site1").id, "right": model.site("cali_right_site1").id}
    worst_pos = worst_rot = worst_tcp = 0.0
    for _ in range(100):
        q = rng.uniform(lim.lower, lim.upper)
        data.qpos[:16] = q
        mujoco.mj_kinematics(model, data)
        poses = fk.from_joints(q)  # TCP poses, base = world
        for k, ee in enumerate(aloha.end_effectors):
            frame_pose = poses[k] @ np.linalg.inv(ee.tcp_offset)
            body = frames[ee.name]
            worst_pos = max(worst_pos, np.linalg.norm(frame_pose[:3, 3] - data.xpos[body]))
            r_err = frame_pose[:3, :3].T @ data.xmat[body].reshape(3, 3)
            worst_rot = max(worst_rot, np.arccos(np.clip((np.trace(r_err) - 1) / 2, -1, 1)))
            worst_tcp = max(worst_tcp, np.linalg.norm(poses[k][:3, 3] - data.site_xpos[sites[ee.name]]))
    assert worst_pos < 1e-4  # 0.1 mm
    assert np.degrees(worst_rot) < 0.01
    assert worst_tcp < 1e-4  # TCP offset = gym-aloha's fingertip calibration site


def test_fk_detects_a_perturbed_model(aloha: RobotConfig, mjcf) -> None:
    """Sanity check of the check itself: a 0.01 rad elbow offset is visible (mm level)."""
    model, data = mjcf
    fk = ForwardKinematics(aloha)
    q = aloha.home_joints.copy()
    data.qpos[:16] = q
    data.qpos[2] += 0.01
    mujoco.mj_kinematics(model, data)
    frame_pose = fk.from_joints(q)[0] @ np.linalg.inv(aloha.end_effectors[0].tcp_offset)
    gap = np.linalg.norm(frame_pose[:3, 3] - data.xpos[model.body("vx300s_left/gripper_link").id])
    assert gap > 1e-3


def test_franka_fk_home_pose_is_plausible(franka: RobotConfig) -> None:
    """Panda home [0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4]: TCP ~0.31 m ahead, ~0.49 m up, pointing down."""
    pose = ForwardKinematics(franka).from_action(franka.home_action)[0]
    assert pose[:3, 3] == pytest.approx([0.307, 0.0, 0.487], abs=0.01)
    assert pose[:3, 2] == pytest.approx([0.0, 0.0, -1.0], abs=1e-6)  # tool z axis points down


def test_shipped_urdf_is_what_the_generator_writes(aloha: RobotConfig) -> None:
    """Guards against hand edits: re-running scripts/generate_aloha_urdf.py reproduces the shipped file."""
    script = Path(__file__).resolve().parents[2] / "scripts" / "generate_aloha_urdf.py"
    spec = importlib.util.spec_from_file_location("generate_aloha_urdf", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.generate(ASSETS) == aloha.urdf_source().read_text()
