"""The scripted operator: deterministic pose streams at its input rate, finishing, scripts per env."""

from __future__ import annotations

import numpy as np
import pytest

from uttg_collect.kinematics import load_robot
from uttg_collect.kinematics.fk import ForwardKinematics
from uttg_collect.sources.base import EpisodeContext, SourceConfigError, SourceContext
from uttg_collect.sources.scripted.noise import NoiseConfig
from uttg_collect.sources.scripted.operator import ScriptedSource

ALOHA = load_robot("aloha")


class _Scene:
    """The cube where it was drawn; a perfect robot that is wherever the last sample told it to be."""

    time = 0.0

    def __init__(self, robot, cube):
        self.robot, self.cube = robot, np.asarray(cube, float)
        self.action = robot.home_action.copy()
        self.tcp = ForwardKinematics(robot).from_action(self.action)

    def follow(self, sample) -> None:
        self.tcp = sample.poses
        self.action[list(self.robot.gripper_indices)] = sample.gripper

    def object_state(self):
        return self.cube

    def measured_action(self):
        return self.action.copy()

    def tcp_poses(self):
        return self.tcp.copy()


def _run(seed: int, noise: NoiseConfig | None = None, env: str = "aloha_transfer_cube", robot=ALOHA):
    source = ScriptedSource(25.0, noise)
    source.open(
        SourceContext(
            robot.action_names, robot.home_action, len(robot.end_effectors), robot.gripper_indices, env_name=env
        )
    )
    scene = _Scene(robot, [0.1, 0.5, 0.02, 1, 0, 0, 0])
    source.start_episode(EpisodeContext(0, seed, scene))
    samples, t = [], 0.0
    while not source.finished() and t < 30.0:
        new = source.poll(t)
        for sample in new:
            scene.follow(sample)
        samples += new
        t += 0.005
    return source, samples


def test_stream_is_deterministic_per_seed_and_at_the_input_rate() -> None:
    _, a = _run(3)
    _, b = _run(3)
    _, c = _run(4)
    assert len(a) == len(b) and all(np.array_equal(x.poses, y.poses) for x, y in zip(a, b))
    assert not np.allclose(a[40].poses, c[40].poses)
    gaps = np.diff([s.t for s in a])
    assert np.median(gaps) == pytest.approx(0.04, abs=1e-3) and gaps.min() > 0.03 and gaps.max() < 0.05
    assert 6.5 < a[-1].t < 11.0  # the script takes ~8.6 s, +-15 % pace per phase, no waiting here


def test_the_operator_waits_for_a_slow_robot() -> None:
    """A robot that never moves: each waiting phase holds its goal for the timeout, then moves on."""
    source = ScriptedSource(25.0)
    source.open(
        SourceContext(ALOHA.action_names, ALOHA.home_action, 2, ALOHA.gripper_indices, env_name="aloha_transfer_cube")
    )
    source.start_episode(EpisodeContext(0, 0, _Scene(ALOHA, [0.1, 0.5, 0.02, 1, 0, 0, 0])))
    t = 0.0
    while not source.finished() and t < 60.0:
        source.poll(t)
        t += 0.01
    assert source.finished() and t > 25.0 and source.stats["waited_ms"] > 20000


def test_targets_are_valid_poses_starting_at_the_robot() -> None:
    _, samples = _run(0, NoiseConfig(drift_mm=0, tremor_mm=0, rotation_deg=0, timing_jitter_ms=0, pace_jitter=0))
    start = ForwardKinematics(ALOHA).from_action(ALOHA.home_action)
    assert np.allclose(samples[0].poses, start, atol=1e-9)  # no jump at the first sample
    for s in samples[::10]:
        rot = s.poses[:, :3, :3]
        assert np.allclose(rot @ rot.transpose(0, 2, 1), np.eye(3), atol=1e-9)
        assert s.gripper.shape == (2,) and np.all((0 <= s.gripper) & (s.gripper <= 1))
    assert samples[-1].gripper.tolist() == [0.0, 1.0]  # left holds the cube, right let go


def test_unknown_env_and_wrong_robot_are_refused() -> None:
    with pytest.raises(SourceConfigError, match="aloha_transfer_cube"):
        _run(0, env="aloha_insertion")
    franka = load_robot("franka")
    with pytest.raises(SourceConfigError, match="end effector"):
        _run(0, env="aloha_transfer_cube", robot=franka)


def test_franka_pinch_offset_matches_the_sim_gripper() -> None:
    """The script's PINCH constant: the 2F-85 pinch site seen from the URDF's panda_hand_tcp."""
    import mujoco

    from uttg_collect.envs.franka import FrankaEnv
    from uttg_collect.sources.scripted.franka_pick import PINCH

    franka = load_robot("franka")
    fk = ForwardKinematics(franka)
    with FrankaEnv() as env:
        env.reset(seed=0, render=False)
        for delta in (0.0, 0.3):
            action = franka.home_action + delta * np.r_[1, 0.5, -0.5, 0.5, 1, -0.5, 1, 0]
            env.data.qpos[:7] = action[:7]
            mujoco.mj_kinematics(env.model, env.data)
            tcp = fk.from_action(action)[0]
            site = env.data.site_xpos[env.model.site("pinch").id]
            assert np.allclose(tcp[:3, 3] + tcp[:3, :3] @ PINCH, site, atol=1e-3)
