"""``uttg_sim_aloha`` / ``uttg_sim_franka``: features, lock-stepped interpolated stepping, resets, replay."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import torch
from lerobot.utils.errors import DeviceNotConnectedError
from lerobot.utils.utils import log_say

from uttg_collect.lerobot_plugin import (
    UttgMujocoCameraConfig,
    UttgSimAloha,
    UttgSimAlohaConfig,
    UttgSimFranka,
    UttgSimFrankaConfig,
)
from uttg_collect.lerobot_plugin.errors import PluginConfigError

ROBOTS = [(UttgSimAloha, UttgSimAlohaConfig, 14, "top"), (UttgSimFranka, UttgSimFrankaConfig, 8, "front")]


@pytest.mark.parametrize(("robot_cls", "config_cls", "joints", "camera"), ROBOTS)
def test_features_cameras_and_stepping(robot_cls, config_cls, joints, camera, registry, tmp_path):
    cameras = {
        camera: UttgMujocoCameraConfig(width=32, height=24),
        "small": UttgMujocoCameraConfig(camera_name=camera, width=16, height=12),
    }
    robot = robot_cls(config_cls(cameras=cameras, fps=25, rate_out=200, calibration_dir=tmp_path), registry=registry)
    obs_features = robot.observation_features  # before connect, as lerobot-record needs
    joint_keys = [k for k, v in obs_features.items() if v is float]
    assert len(joint_keys) == joints and list(robot.action_features) == joint_keys
    assert all(v is float for v in robot.action_features.values())
    assert obs_features[camera] == (24, 32, 3) and obs_features["small"] == (12, 16, 3)
    assert len(robot.cameras) == 2 and not robot.is_connected
    with pytest.raises(DeviceNotConnectedError):
        robot.get_observation()

    robot.connect()
    try:
        obs = robot.get_observation()
        assert obs[camera].shape == (24, 32, 3) and obs[camera].dtype == np.uint8 and obs[camera].any()
        assert obs["small"].shape == (12, 16, 3)
        start = np.array([obs[k] for k in joint_keys])
        goal = start + 0.05
        commands = []
        env = robot._env
        original = env.set_command

        def spy(action):
            commands.append(np.array(action, dtype=float))
            return original(action)

        env.set_command = spy
        for step in range(1, 4):
            sent = robot.send_action({k: torch.tensor(v) for k, v in zip(joint_keys, goal, strict=True)})  # 0-d tensors
            assert robot.sim_time == step / 25  # exactly 1/fps per call
            assert env.time == pytest.approx(step / 25, abs=env.dt)  # the physics steps that start before it
        assert env.time == pytest.approx(3 / 25, abs=1e-9)  # 0.12 s = 60 physics steps: no drift
        clipped = np.clip(goal, env.action_lower, env.action_upper)
        assert list(sent) == joint_keys and np.allclose(list(sent.values()), clipped)
        first_step = np.array(commands[:8])  # 200 Hz / 25 fps = 8 sub-ticks, linear from start to goal
        fractions = (first_step - start)[:, 0] / 0.05
        assert fractions == pytest.approx(np.arange(1, 9) / 8)
        moved = np.array([robot.get_observation()[k] for k in joint_keys])
        assert not np.allclose(moved, start)
    finally:
        robot.disconnect()
    assert not robot.is_connected


def test_bad_actions_and_cameras_are_refused(aloha_robot, tmp_path, registry):
    with pytest.raises(PluginConfigError, match="left_waist"):
        aloha_robot.send_action({"left_waist": 0.0})
    values = {k: 0.0 for k in aloha_robot.action_keys}
    values["right_gripper"] = float("nan")
    with pytest.raises(ValueError, match="right_gripper"):
        aloha_robot.send_action(values)
    from lerobot.cameras.opencv.configuration_opencv import OpenCVCameraConfig

    with pytest.raises(PluginConfigError, match="uttg_mujoco"):
        UttgSimAloha(
            UttgSimAlohaConfig(
                id="other",
                cameras={"top": OpenCVCameraConfig(index_or_path=0, width=64, height=48, fps=30)},
                calibration_dir=tmp_path,
            ),
            registry=registry,
        )


def test_dot_pos_keys_are_accepted_and_replay_reproduces_the_recording(registry, tmp_path):
    def run(robot, actions):
        states = []
        for action in actions:
            robot.send_action(action)
            obs = robot.get_observation()
            states.append([obs[k] for k in robot.action_keys])
        return np.array(states)

    config = UttgSimAlohaConfig(cameras={}, seed=7, calibration_dir=tmp_path)
    first = UttgSimAloha(config, registry=registry)
    first.connect()
    home = np.array([first.get_observation()[k] for k in first.action_keys])
    wave = [home + 0.2 * np.sin(np.linspace(0, 1, 14) + 0.1 * i) for i in range(20)]
    recorded = run(first, [dict(zip(first.action_keys, a, strict=True)) for a in wave])
    scene = first.snapshot().scene
    first.disconnect()

    second = UttgSimAloha(config, registry=registry)  # a new process would do the same: connect() resets
    second.connect()
    assert second.snapshot().scene == scene
    replayed = run(
        second, [{f"{k}.pos": torch.tensor(v) for k, v in zip(second.action_keys, a, strict=True)} for a in wave]
    )
    second.disconnect()
    np.testing.assert_array_equal(replayed, recorded)


def test_episode_announcement_resets_the_scene(aloha_robot, caplog):
    caplog.set_level(logging.INFO)
    robot = aloha_robot
    robot.send_action(dict(zip(robot.action_keys, robot.home_action + 0.1, strict=True)))
    before = robot.snapshot()
    log_say("Recording episode 0", play_sounds=False)  # the scene is used already: episode 0 again from scratch
    robot.get_observation()
    again = robot.snapshot()
    assert again.resets == before.resets + 1 and again.time == 0.0 and again.scene == before.scene
    log_say("Recording episode 3", play_sounds=False)
    robot.get_observation()
    third = robot.snapshot()
    assert third.episode == 3 and third.scene["seed"] == 3 and third.scene["cube_pose"] != before.scene["cube_pose"]
    log_say("Recording episode 3", play_sounds=False)  # fresh scene of that episode: kept
    robot.get_observation()
    assert robot.snapshot().resets == third.resets


def test_rendering_ahead_gives_the_synchronous_observations(registry, tmp_path, caplog):
    """Images rendered on the worker when send_action returns equal those rendered when asked, through resets."""
    caplog.set_level(logging.INFO)  # the episode announcements are INFO records
    from uttg_collect.envs.rendering import CameraRig, RenderConfig
    from uttg_collect.lerobot_plugin.registry import SimRobotRegistry

    def make(render_ahead, reg):
        config = UttgSimAlohaConfig(
            cameras={"top": UttgMujocoCameraConfig(width=64, height=48)}, seed=3, calibration_dir=tmp_path
        )
        robot = UttgSimAloha(config, registry=reg)
        robot.render_ahead = render_ahead
        robot.connect()
        return robot

    ahead, plain = make(True, registry), make(False, SimRobotRegistry())
    direct = CameraRig(ahead._env.model, ["top"], RenderConfig(width=64, height=48))  # on this thread
    try:
        home = ahead.home_action
        for i in range(8):
            if i == 5:  # an announced reset outdates the render already in flight
                log_say("Recording episode 2", play_sounds=False)
            observations = [robot.get_observation() for robot in (ahead, plain)]
            assert ahead._cameras._ahead is None  # collected (or outdated and dropped)
            for key in ahead.action_keys:
                assert observations[0][key] == observations[1][key]
            np.testing.assert_array_equal(observations[0]["top"], observations[1]["top"])
            np.testing.assert_array_equal(observations[0]["top"], direct.render(ahead._env.data)["top"])
            action = dict(zip(ahead.action_keys, home + 0.3 * np.sin(0.4 * i + np.arange(14)), strict=True))
            for robot in (ahead, plain):
                robot.send_action(action)
            assert ahead._cameras._ahead is not None and plain._cameras._ahead is None
        assert ahead.snapshot().episode == 2 and ahead.snapshot().resets == 2
    finally:
        direct.close()
        ahead.disconnect()  # with a render in flight
        plain.disconnect()
