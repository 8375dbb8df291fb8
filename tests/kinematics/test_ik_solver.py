"""PlaCo IK: accurate on reachable streams, finite/continuous/bounded on unreachable and singular targets."""

from __future__ import annotations

import numpy as np
import pytest

from uttg_collect.kinematics import InvalidPoseError, RobotConfig
from uttg_collect.kinematics.ik import PoseIK
from uttg_collect.kinematics.pose import pose_from_xyz_rpy


def smooth_stream(robot: RobotConfig, seconds: float, rate: float, seed: int = 0) -> np.ndarray:
    """A smooth in-limit joint trajectory around home at ``rate`` Hz, as actions ``(N, A)``."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, 1.0 / rate)
    actions = np.tile(robot.home_action, (len(t), 1))
    for i in robot.arm_indices:
        actions[:, i] += 0.35 * np.sin(2 * np.pi * rng.uniform(0.08, 0.2) * t + rng.uniform(0, 2 * np.pi))
    lim = robot.action_limits()
    return np.clip(actions, lim.lower + 0.05, lim.upper - 0.05)


def max_step_ratio(robot: RobotConfig, q_prev: np.ndarray, q: np.ndarray, dt: float) -> float:
    """Largest |Δq| / (v_max dt) over the arm joints (<= 1 means within the velocity limit)."""
    lim = robot.joint_limits()
    cols = list(robot.arm_joint_indices)
    return float(np.max(np.abs(q[cols] - q_prev[cols]) / (lim.velocity[cols] * dt)))


@pytest.mark.parametrize("name", ["aloha", "franka"])
def test_reachable_stream_is_tracked_precisely(name: str, request) -> None:
    robot: RobotConfig = request.getfixturevalue(name)
    ik: PoseIK = request.getfixturevalue(f"{name}_ik")
    actions = smooth_stream(robot, seconds=6.0, rate=25.0)
    targets = ik.forward(actions)
    ik.reset(actions[0])
    pos, rot = [], []
    for k in range(len(actions)):
        res = ik.solve(targets[k])
        pos.append(res.pos_err_mm)
        rot.append(res.rot_err_deg)
    assert np.percentile(pos, 95) < 1.0
    assert np.percentile(rot, 95) < 0.5
    assert np.max(pos) < 2.0


def test_bimanual_arms_are_solved_together_and_independently(aloha: RobotConfig, aloha_ik: PoseIK) -> None:
    home = aloha_ik.forward(aloha.home_action)
    target = home.copy()
    target[0, :3, 3] += [0.03, 0.0, 0.02]  # move only the left TCP
    for _ in range(10):
        res = aloha_ik.solve(target)
    assert res.pos_err_mm < 0.1
    right = aloha.end_effectors[1].action_indices
    assert res.action[list(right)] == pytest.approx(aloha.home_action[list(right)], abs=1e-6)


def test_tcp_offset_is_honoured(franka: RobotConfig, franka_ik: PoseIK) -> None:
    target = franka_ik.forward(franka.home_action)[0]
    target[:3, 3] += [0.02, -0.02, 0.03]
    for _ in range(10):
        res = franka_ik.solve(target)
    assert res.pos_err_mm < 0.05
    tcp = franka_ik.forward(res.action)[0]  # FK reports the TCP, 0.1034 m beyond panda_hand
    assert tcp[:3, 3] == pytest.approx(target[:3, 3], abs=1e-4)


@pytest.mark.parametrize("name", ["aloha", "franka"])
def test_unreachable_targets_stay_finite_bounded_and_report_residual(name: str, request) -> None:
    robot: RobotConfig = request.getfixturevalue(name)
    ik: PoseIK = request.getfixturevalue(f"{name}_ik")
    rng = np.random.default_rng(7)
    lim = robot.joint_limits()
    q_prev = ik.q
    n_ee = len(robot.end_effectors)
    residuals = []
    for _ in range(300):
        directions = rng.normal(size=(n_ee, 3))
        far = directions / np.linalg.norm(directions, axis=1, keepdims=True) * rng.uniform(2.0, 4.0, (n_ee, 1))
        targets = np.stack([pose_from_xyz_rpy(p, rng.uniform(-np.pi, np.pi, 3)) for p in far])
        res = ik.solve(targets, dt=0.04)
        assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.action))
        assert np.all(res.q >= lim.lower - 1e-9) and np.all(res.q <= lim.upper + 1e-9)
        assert max_step_ratio(robot, q_prev, res.q, 0.04) <= 1.0 + 1e-9
        residuals.append(res.pos_err_mm)
        q_prev = res.q
    assert min(residuals) > 500.0  # 2-4 m from the base: far outside the workspace, honestly reported


def test_unreachable_target_gives_closest_reach(franka: RobotConfig, franka_ik: PoseIK) -> None:
    """A target 2 m straight ahead: the arm stretches toward it, and the residual shrinks toward the reach gap."""
    target = franka_ik.forward(franka.home_action)[0]
    target[:3, 3] = [2.0, 0.0, 0.4]
    first = franka_ik.solve(target).pos_err_mm
    for _ in range(200):
        res = franka_ik.solve(target)
    reach = np.linalg.norm(franka_ik.forward(res.action)[0][:3, 3] - [0, 0, 0.333])  # from the shoulder
    assert res.pos_err_mm < first - 100.0
    assert reach > 0.75  # close to the Panda's ~0.85 m reach from the shoulder


def test_singular_start_and_target_are_continuous(aloha: RobotConfig, aloha_ik: PoseIK) -> None:
    """Wrist singularity (wrist_angle = 0 aligns forearm_roll and wrist_rotate): no jumps, no NaN."""
    singular = aloha.home_action.copy()
    singular[[3, 4, 5]] = 0.0
    aloha_ik.reset(singular)
    target = aloha_ik.forward(singular)
    rot_about_z = pose_from_xyz_rpy([0, 0, 0], [0, 0, 0.6])
    target[0] = target[0] @ rot_about_z  # a rotation the singular wrist cannot produce instantly
    q_prev = aloha_ik.q
    for _ in range(50):
        res = aloha_ik.solve(target, dt=0.02)
        assert np.all(np.isfinite(res.q))
        assert max_step_ratio(aloha, q_prev, res.q, 0.02) <= 1.0 + 1e-9
        q_prev = res.q
    assert res.rot_err_deg < 1.0  # it gets out of the singularity and reaches the target


@pytest.mark.parametrize(
    "bad",
    [
        np.full((4, 4), np.nan),
        np.vstack([np.eye(4)[:3], [0.0, 0.0, 0.0, np.inf]]),
        np.diag([2.0, 1.0, 1.0, 1.0]),  # scaled, not orthonormal
        np.diag([-1.0, 1.0, 1.0, 1.0]),  # reflection: orthonormal, det -1
        np.eye(3),  # wrong shape
    ],
)
def test_invalid_poses_are_rejected_without_changing_state(
    bad: np.ndarray, franka: RobotConfig, franka_ik: PoseIK
) -> None:
    target = franka_ik.forward(franka.home_action)[0]
    target[:3, 3] += 0.05
    franka_ik.solve(target)
    q_before, a_before = franka_ik.q, franka_ik.action
    with pytest.raises(InvalidPoseError):
        franka_ik.solve(bad)
    assert franka_ik.q == pytest.approx(q_before, abs=0)
    assert franka_ik.action == pytest.approx(a_before, abs=0)
    franka_ik.solve(target)  # the stream continues


def test_bimanual_needs_both_targets(aloha_ik: PoseIK) -> None:
    with pytest.raises(InvalidPoseError, match=r"\(2, 4, 4\)"):
        aloha_ik.solve(np.eye(4))


def test_gripper_values_pass_through(aloha: RobotConfig, aloha_ik: PoseIK) -> None:
    target = aloha_ik.forward(aloha.home_action)
    res = aloha_ik.solve(target, gripper=[0.8, 0.2])
    assert res.action[[6, 13]] == pytest.approx([0.8, 0.2])
    assert aloha_ik.solve(target).action[[6, 13]] == pytest.approx([0.8, 0.2])  # carried over


def test_warm_start_reuses_previous_solution(franka: RobotConfig, franka_ik: PoseIK) -> None:
    target = franka_ik.forward(franka.home_action)[0]
    target[:3, 3] += [0.05, 0.05, -0.05]
    iterations = [franka_ik.solve(target).iterations for _ in range(6)]
    assert iterations[-1] <= 2  # already converged: the warm start makes later solves trivial
    assert franka_ik.solve(target).pos_err_mm < 0.01
