"""ALOHA env: reset poses, output-rate stepping, layout, rewards, scripted transfer success and failure."""

from __future__ import annotations

import numpy as np
import pytest
from scripted import aloha_transfer

from uttg_collect.envs.aloha import FINGER_CLOSED, FINGER_OPEN, AlohaEnv
from uttg_collect.envs.aloha_tasks import sample_cube
from uttg_collect.envs.errors import EpisodeEndedError, InvalidSceneError


def test_reset_places_the_cube_where_asked(aloha):
    aloha.reset(cube_pose=[0.12, 0.45, 0.05, 1, 0, 0, 0])
    np.testing.assert_allclose(aloha.object_state(), [0.12, 0.45, 0.05, 1, 0, 0, 0])
    assert aloha.scene_state()["cube_pose"] == pytest.approx([0.12, 0.45, 0.05, 1, 0, 0, 0])
    aloha.advance_to(0.5)  # falls 3 cm onto the table and rests there
    np.testing.assert_allclose(aloha.object_state()[:3], [0.12, 0.45, 0.02], atol=1e-4)


def test_seeded_reset_is_reproducible_and_in_gym_aloha_ranges(aloha):
    aloha.reset(seed=7)
    first = aloha.object_state().copy()
    aloha.reset(seed=7)
    np.testing.assert_array_equal(aloha.object_state(), first)
    np.testing.assert_allclose(first, sample_cube(np.random.RandomState(7))["cube_pose"])
    assert 0.0 <= first[0] <= 0.2 and 0.4 <= first[1] <= 0.6
    assert aloha.scene_state()["seed"] == 7
    aloha.reset(seed=8)
    assert not np.allclose(aloha.object_state(), first)


def test_insertion_takes_peg_and_socket_poses():
    with AlohaEnv("insertion") as env:
        env.reset(peg_pose=[0.15, 0.5, 0.05], socket_pose=[-0.15, 0.5, 0.05])
        np.testing.assert_allclose(env.object_state()[[0, 1, 7, 8]], [0.15, 0.5, -0.15, 0.5])
        with pytest.raises(InvalidSceneError, match="cube_pose"):
            env.reset(cube_pose=[0.1, 0.5, 0.05])


def test_bad_pose_is_rejected(aloha):
    with pytest.raises(InvalidSceneError, match="non-finite"):
        aloha.reset(cube_pose=[np.nan, 0.5, 0.05])
    with pytest.raises(InvalidSceneError, match="zero quaternion"):
        aloha.reset(cube_pose=[0.1, 0.5, 0.05, 0, 0, 0, 0])
    with pytest.raises(EpisodeEndedError, match="reset"):
        aloha.advance_to(0.02)  # a refused reset leaves no episode to step


def test_observation_layout_matches_gym_aloha(aloha):
    obs = aloha.reset(seed=0)
    assert obs.qpos.shape == obs.qvel.shape == (14,)
    np.testing.assert_allclose(obs.qpos, aloha.home_action)
    assert obs.qpos[6] == pytest.approx((0.02239 - FINGER_CLOSED) / (FINGER_OPEN - FINGER_CLOSED))
    assert aloha.action_names[6] == "left_gripper" and aloha.action_names[13] == "right_gripper"


@pytest.mark.parametrize("rate", [200.0, 500.0])
def test_command_applies_from_first_physics_step_at_or_after_its_tick(aloha, rate):
    aloha.reset(seed=0)
    target = aloha.home_action
    for k in range(int(rate * 0.3)):
        t_k = k / rate
        target[0] = min(0.3, 3.0 * t_k)  # a fast ramp on the left waist, then hold
        aloha.set_command(target)
        first_step_start = aloha.time  # the next physics step starts here and uses the new command
        aloha.advance_to((k + 1) / rate)
        assert t_k - 1e-12 <= first_step_start < t_k + aloha.dt
        assert aloha.time >= (k + 1) / rate - 1e-12  # every step starting before the next tick has run
    assert aloha.data.ctrl[0] == pytest.approx(0.3)
    # the waist followed, up to its friction band (frictionloss 50 N m / kp 800 = 0.06 rad)
    assert aloha.observe(render=False).qpos[0] == pytest.approx(0.3, abs=0.07)


def test_advance_rounds_to_whole_physics_steps(aloha):
    aloha.reset(seed=0)
    aloha.advance(0.005)  # steps starting at 0, 2, 4 ms
    assert aloha.time == pytest.approx(0.006)
    aloha.advance_to(0.006)  # nothing left to do
    assert aloha.time == pytest.approx(0.006)


def test_gripper_maps_to_mirrored_finger_slides(aloha):
    aloha.reset(seed=0)
    action = aloha.home_action
    action[6], action[13] = 1.0, 0.0
    aloha.set_command(action)
    ctrl = aloha.data.ctrl
    assert ctrl[6] == pytest.approx(FINGER_OPEN) and ctrl[7] == pytest.approx(-FINGER_OPEN)
    assert ctrl[14] == pytest.approx(FINGER_CLOSED) and ctrl[15] == pytest.approx(-FINGER_CLOSED)
    aloha.advance_to(1.0)
    qpos = aloha.observe(render=False).qpos
    assert qpos[6] > 0.9 and qpos[13] < 0.15  # MuJoCo clamps the fingers to 0.021..0.057 m


@pytest.mark.parametrize("rate", [200.0, 500.0])
def test_scripted_transfer_succeeds(aloha, rate):
    aloha.reset(cube_pose=[0.0, 0.5, 0.05])
    status = aloha_transfer(aloha, believed_cube=[0.0, 0.5, 0.05], rate=rate)
    assert status.success and status.max_reward == 4
    assert aloha.object_state()[2] > 0.1  # handed over in the air
    assert not status.done and status.clipped_commands == 0


def test_scripted_transfer_fails_when_the_cube_is_elsewhere(aloha):
    aloha.reset(cube_pose=[0.15, 0.42, 0.05])
    status = aloha_transfer(aloha, believed_cube=[0.0, 0.5, 0.05], rate=200.0)
    assert not status.success and status.max_reward < 2


def test_insertion_reward_four_when_peg_touches_pin():
    with AlohaEnv("insertion") as env:
        env.reset(peg_pose=[0.15, 0.5, 0.05], socket_pose=[-0.15, 0.5, 0.05])
        env.advance_to(0.1)
        assert env.reward == 0
        # the peg inside the socket, overlapping the pin's end: the contact "red_peg"-"pin" scores 4
        env.reset(peg_pose=[-0.15 + 0.095, 0.5, 0.05], socket_pose=[-0.15, 0.5, 0.05])
        env.advance_to(0.02)
        assert env.max_reward == 4 and env.success
