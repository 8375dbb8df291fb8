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
