"""A pose stream with bad samples is solved at input rate; bad samples are counted and skipped."""

from __future__ import annotations

import numpy as np
import pytest

from uttg_collect.kinematics import RobotConfig
from uttg_collect.kinematics.ik import PoseIK
from uttg_collect.kinematics.pose_stream import solve_pose_stream


def test_pose_stream_with_invalid_samples(aloha: RobotConfig, aloha_ik: PoseIK) -> None:
    t = np.arange(0.0, 4.0, 0.04)
    actions = np.tile(aloha.home_action, (len(t), 1))
    actions[:, 0] += 0.3 * np.sin(t)
    actions[:, 8] -= 0.2 * np.sin(1.3 * t)
    poses = aloha_ik.forward(actions)
    poses[10, 0, 0, 0] = np.nan
    poses[20, 1, :3, :3] *= 1.1  # not orthonormal
    grip = np.stack([np.linspace(0, 1, len(t)), np.linspace(1, 0, len(t))], axis=1)
    start = aloha.home_action.copy()
    start[[0, 1, 7, 8]] += 0.4  # start away from the first target: the first sample settles onto it
    res = solve_pose_stream(aloha_ik, t, poses, gripper=grip, start_action=start)
    assert res.n_invalid == 2 and not res.valid[10] and not res.valid[20]
    assert res.action.shape == (len(t) - 2, 14) and np.isfinite(res.action).all()
    assert res.action[:, [6, 13]] == pytest.approx(grip[res.valid])
    assert res.action[:, :6] == pytest.approx(actions[res.valid][:, :6], abs=1e-3)
    summary = res.summary()
    assert summary["ik_pos_err_mm_p95"] < 1.0 and summary["ik_rot_err_deg_p95"] < 0.5
    assert summary["ik_invalid_poses"] == 2 and summary["ik_ms_p99"] > 0


def test_single_arm_stream_accepts_n_4_4(franka: RobotConfig, franka_ik: PoseIK) -> None:
    t = np.arange(0.0, 1.0, 0.04)
    actions = np.tile(franka.home_action, (len(t), 1))
    actions[:, 0] += 0.2 * t
    poses = franka_ik.forward(actions)[:, 0]  # (N, 4, 4)
    res = solve_pose_stream(franka_ik, t, poses)
    assert res.n_invalid == 0 and res.pos_err_mm.max() < 0.5


# ---- workspace bound of the pose stream (kinematics.workspace) ---------------------------------------------
@pytest.mark.parametrize("name", ["aloha", "franka"])
def test_reach_bound_holds_for_every_sampled_configuration_and_is_tight(name: str, request) -> None:
    from uttg_collect.kinematics.fk import ForwardKinematics
    from uttg_collect.kinematics.workspace import arm_reaches

    robot: RobotConfig = request.getfixturevalue(name)
    reaches = arm_reaches(robot)
    limits = robot.joint_limits(apply_factors=False)
    q = np.random.default_rng(7).uniform(limits.lower, limits.upper, (2000, robot.num_joints))
    tcp = ForwardKinematics(robot).from_joints(q)[:, :, :3, 3]
    assert len(reaches) == len(robot.end_effectors)
    for k, arm in enumerate(reaches):
        distance = np.linalg.norm(tcp[:, k] - arm.center, axis=1)
        assert distance.max() <= arm.reach + 1e-9  # a strict upper bound: no reachable pose is rejected
        assert distance.max() >= 0.85 * arm.reach  # and not a vacuous one


def test_aloha_arms_are_centred_on_their_shoulders(aloha: RobotConfig) -> None:
    from uttg_collect.kinematics.workspace import arm_reaches, reaches_for

    left, right = arm_reaches(aloha)
    assert left.center == pytest.approx([-0.469, 0.5, 0.079], abs=1e-3)
    assert right.center == pytest.approx([0.469, 0.5, 0.079], abs=1e-3)
    # vx300s: 0.048 + hypot(0.06, 0.3)... summed link offsets from the waist to the TCP
    assert left.reach == pytest.approx(right.reach) and 0.8 < left.reach < 0.95
    by_layout = reaches_for(None, aloha.action_names, 2)
    assert by_layout is not None and [r.reach for r in by_layout] == pytest.approx([left.reach, right.reach])
    assert reaches_for(None, tuple(f"j{i}" for i in range(14)), 2) is None
