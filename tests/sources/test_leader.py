"""The leader source with a fake LeRobot teleoperator: joint maps, leader FK -> follower IK, device failures."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from tests.sources.fakeleader import FakeLeaderConfig
from uttg_collect.kinematics import load_robot
from uttg_collect.kinematics.fk import ForwardKinematics
from uttg_collect.pipeline.source_factory import build_source
from uttg_collect.sources.base import EpisodeContext, SourceConfigError, SourceContext, SourceStartError
from uttg_collect.sources.configs import LeaderSourceConfig
from uttg_collect.sources.joint_map import JointMapEntry

ALOHA = load_robot("aloha")
FRANKA = load_robot("franka")


def _context(robot) -> SourceContext:
    return SourceContext(
        robot.action_names, robot.home_action, len(robot.end_effectors), robot.gripper_indices, now=time.perf_counter
    )


def _samples(source, n: int, timeout: float = 3.0) -> list:
    out, deadline = [], time.monotonic() + timeout
    while len(out) < n and time.monotonic() < deadline and source.failure() is None:
        source.wait(0.05)
        out += source.poll(0.0)
    return out


class _Scene:
    def __init__(self, robot):
        self.robot, self.fk = robot, ForwardKinematics(robot)

    time = 0.0

    def object_state(self):
        return np.zeros(7)

    def measured_action(self):
        return self.robot.home_action.copy()

    def tcp_poses(self):
        return self.fk.from_action(self.robot.home_action)


def test_joint_map_sign_scale_offset(tmp_path) -> None:
    teleop = FakeLeaderConfig(calibration_dir=tmp_path, rest={"waist.pos": 10.0, "grip.pos": 50.0, "extra": 1.0})
    config = LeaderSourceConfig(
        teleop=teleop,
        rate_hz=200.0,
        joint_map=[
            JointMapEntry(name="right_waist", key="waist.pos", sign=-1.0, scale=math.pi / 180, offset=0.1),
            JointMapEntry(name="right_gripper", key="grip.pos", scale=0.01),
        ],
    )
    source = build_source(config, "aloha")
    source.open(_context(ALOHA))
    try:
        samples = _samples(source, 5)
    finally:
        source.close()
    assert len(samples) >= 5 and source.kind == "joints" and source.live
    q = samples[0].q
    assert q[7] == pytest.approx(-math.radians(10.0) + 0.1)
    assert q[13] == pytest.approx(0.5)
    unmapped = [i for i in range(14) if i not in (7, 13)]
    assert np.allclose(q[unmapped], ALOHA.home_action[unmapped])  # unmapped joints hold home
    assert all(b.t > a.t for a, b in zip(samples, samples[1:])) and samples[0].t <= samples[0].t_arrival


def test_identity_map_reads_dot_pos_keys(tmp_path) -> None:
    rest = {f"{name}.pos": float(v) + 0.05 for name, v in zip(FRANKA.action_names, FRANKA.home_action)}
    source = build_source(LeaderSourceConfig(teleop=FakeLeaderConfig(calibration_dir=tmp_path, rest=rest)), "franka")
    source.open(_context(FRANKA))
    try:
        sample = _samples(source, 1)[0]
    finally:
        source.close()
    assert np.allclose(sample.q, FRANKA.home_action + 0.05)


def _fk_samples(tmp_path, anchor: str) -> tuple[list, int]:
    rest = {f"{name}.pos": float(v) for name, v in zip(FRANKA.action_names, FRANKA.home_action)}
    teleop = FakeLeaderConfig(calibration_dir=tmp_path, rest=rest, amplitude=0.2)
    source = build_source(
        LeaderSourceConfig(teleop=teleop, mapping="fk", leader_robot="franka", rate_hz=200.0, anchor=anchor), "franka"
    )
    source.open(_context(FRANKA))
    source.start_episode(EpisodeContext(0, 0, _Scene(FRANKA)))
    try:
        samples = _samples(source, 10)
    finally:
        source.close()
    assert source.kind == "poses" and samples[-1].poses.shape == (1, 4, 4)
    return samples, source.teleop.reads


def test_fk_mapping_absolute_gives_the_leader_tcp(tmp_path) -> None:
    """Leader and follower both Frankas: every pose target is the FK of a leader reading."""
    samples, reads = _fk_samples(tmp_path, "absolute")
    fk = ForwardKinematics(FRANKA)
    candidates = [
        fk.from_action(FRANKA.home_action + 0.2 * math.sin(2 * math.pi * n / 100.0))[0] for n in range(1, reads + 1)
    ]
    for sample in (samples[0], samples[-1]):
        assert min(np.abs(c - sample.poses[0]).max() for c in candidates) < 1e-9
    assert samples[-1].gripper.shape == (1,)


def test_fk_mapping_relative_starts_at_the_follower_pose(tmp_path) -> None:
    samples, _ = _fk_samples(tmp_path, "relative")
    start = ForwardKinematics(FRANKA).from_action(FRANKA.home_action)[0]
    assert np.allclose(samples[0].poses[0], start, atol=1e-12)  # anchored: no jump at the first sample
    assert not np.allclose(samples[-1].poses[0], start, atol=1e-4)  # then it follows the leader's motion


def test_connect_failure_names_the_port(tmp_path) -> None:
    teleop = FakeLeaderConfig(calibration_dir=tmp_path, rest={"x.pos": 0.0}, fail_connect=True, port="/dev/ttyACM7")
    source = build_source(LeaderSourceConfig(teleop=teleop), "aloha")
    with pytest.raises(SourceStartError, match="/dev/ttyACM7"):
        source.open(_context(ALOHA))


def test_unknown_keys_list_what_the_leader_sends(tmp_path) -> None:
    teleop = FakeLeaderConfig(calibration_dir=tmp_path, rest={"shoulder_pan.pos": 0.0})
    source = build_source(
        LeaderSourceConfig(teleop=teleop, joint_map=[JointMapEntry("left_waist", "waist.pos")]), "aloha"
    )
    with pytest.raises(SourceConfigError, match="shoulder_pan.pos"):
        source.open(_context(ALOHA))


def test_device_dying_mid_stream_marks_the_source_failed(tmp_path) -> None:
    teleop = FakeLeaderConfig(calibration_dir=tmp_path, rest={"left_waist.pos": 0.0}, fail_after=5)
    source = build_source(LeaderSourceConfig(teleop=teleop, rate_hz=500.0), "aloha")
    source.open(_context(ALOHA))
    try:
        deadline = time.monotonic() + 3.0
        while source.failure() is None and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        source.close()
    assert "stopped answering" in source.failure() and "/dev/fake-leader0" in source.failure()
