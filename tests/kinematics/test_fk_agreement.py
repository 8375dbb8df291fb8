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


#: Measured 2026-12-16 over 2 000 random configurations: frame position 2.8e-13 m, TCP 3.4e-13 m,
#: rotation |R - I|_F 5.9e-13 (both arms). The bounds keep ~300x margin for other BLAS/compilers.
FK_POSITION_TOL_M = 1e-10
FK_ROTATION_TOL = 1e-10  # |R_urdf^T R_mjcf - I|_F ~ sqrt(2) x angle [rad]


def test_fk_matches_mjcf_at_200_random_configurations(aloha: RobotConfig, mjcf) -> None:
    """Same kinematic chain to round-off: URDF FK equals MuJoCo's body frames and fingertip sites."""
    model, data = mjcf
    fk = ForwardKinematics(aloha)
    lim = aloha.joint_limits(apply_factors=False)
    rng = np.random.default_rng(1234)
    frames = {ee.name: model.body(ee.frame).id for ee in aloha.end_effectors}
    sites = {"left": model.site("cali_left_site1").id, "right": model.site("cali_right_site1").id}
    worst_pos = worst_rot = worst_tcp = 0.0
    for _ in range(200):
        q = rng.uniform(lim.lower, lim.upper)
        data.qpos[:16] = q
        mujoco.mj_kinematics(model, data)
        poses = fk.from_joints(q)  # TCP poses, base = world
        for k, ee in enumerate(aloha.end_effectors):
            frame_pose = poses[k] @ np.linalg.inv(ee.tcp_offset)
            body = frames[ee.name]
            worst_pos = max(worst_pos, np.linalg.norm(frame_pose[:3, 3] - data.xpos[body]))
            # Frobenius norm, not arccos of the trace: arccos(1 - eps) cannot resolve angles below ~1e-8 rad.
            r_err = frame_pose[:3, :3].T @ data.xmat[body].reshape(3, 3)
            worst_rot = max(worst_rot, np.linalg.norm(r_err - np.eye(3)))
            worst_tcp = max(worst_tcp, np.linalg.norm(poses[k][:3, 3] - data.site_xpos[sites[ee.name]]))
    assert worst_pos < FK_POSITION_TOL_M
    assert worst_rot < FK_ROTATION_TOL
    assert worst_tcp < FK_POSITION_TOL_M  # TCP offset = gym-aloha's fingertip calibration site


def test_fk_detects_a_perturbed_model(aloha: RobotConfig, mjcf) -> None:
    """Sanity check of the check itself: a 1e-7 rad elbow offset is far above the tolerance."""
    model, data = mjcf
    fk = ForwardKinematics(aloha)
    q = aloha.home_joints.copy()
    data.qpos[:16] = q
    data.qpos[2] += 1e-7
    mujoco.mj_kinematics(model, data)
    frame_pose = fk.from_joints(q)[0] @ np.linalg.inv(aloha.end_effectors[0].tcp_offset)
    gap = np.linalg.norm(frame_pose[:3, 3] - data.xpos[model.body("vx300s_left/gripper_link").id])
    assert gap > 10 * FK_POSITION_TOL_M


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
