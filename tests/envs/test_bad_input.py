"""Bad input: rejected before the sim is touched, clipped and counted, or ending the episode with a reason."""

from __future__ import annotations

import numpy as np
import pytest

from uttg_collect.envs import assets, make_env
from uttg_collect.envs.errors import EpisodeEndedError, InvalidActionError, SceneAssetError


@pytest.fixture(params=["aloha_transfer_cube", "franka_pick_cube"])
def env(request):
    with make_env(request.param) as env:
        env.reset(seed=0)
        yield env


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda a: a[:-1], "expected"),
        (lambda a: np.append(a, 0.0), "expected"),
        (lambda a: np.where(np.arange(a.size) == 2, np.nan, a), "non-finite"),
        (lambda a: np.where(np.arange(a.size) == 0, np.inf, a), "non-finite"),
        (lambda a: ["x"] * a.size, "not numeric"),
    ],
    ids=["short", "long", "nan", "inf", "text"],
)
def test_invalid_action_raises_before_touching_the_sim(env, mutate, message):
    ctrl_before, time_before = env.data.ctrl.copy(), env.time
    with pytest.raises(InvalidActionError, match=message):
        env.set_command(mutate(env.home_action))
    with pytest.raises(InvalidActionError):
        env.step_until(0.1, mutate(env.home_action))
    np.testing.assert_array_equal(env.data.ctrl, ctrl_before)
    assert env.time == time_before
    env.advance_to(0.02)  # the env stays usable


def test_nan_message_names_the_joint(env):
    action = env.home_action
    action[1] = np.nan
    with pytest.raises(InvalidActionError, match=env.action_names[1]):
        env.set_command(action)


def test_out_of_range_commands_are_clipped_and_counted(env):
    action = env.home_action
    action[0] = env.action_upper[0] + 1.0
    action[-1] = -0.5  # gripper below "closed"
    assert env.set_command(action) == 2
    assert env.command[0] == env.action_upper[0] and env.command[-1] == 0.0
    env.set_command(env.home_action)
    status = env.advance_to(0.02)
    assert status.clipped_commands == 1 and status.clipped_values == 2
    env.reset(seed=0)
    assert env.status().clipped_commands == 0


def test_unstable_simulation_ends_the_episode_with_a_reason(env, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its warnings to MUJOCO_LOG.TXT in the working directory
    env.data.qvel[2] = np.inf  # what a blown-up solver leaves behind
    status = env.advance_to(0.1)
    assert status.done and "unstable" in status.reason
    assert status.time < 0.1
    with pytest.raises(EpisodeEndedError, match="reset"):
        env.advance_to(0.2)
    env.reset(seed=0)
    assert not env.done and env.advance_to(0.02).reason is None


def test_missing_package_names_what_to_install(monkeypatch):
    monkeypatch.setattr(assets.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(SceneAssetError, match="uv pip install gym-aloha"):
        assets.gym_aloha_asset("bimanual_viperx_transfer_cube.xml")
    with pytest.raises(SceneAssetError, match="gym-hil"):
        make_env("franka_pick_cube")


def test_missing_asset_file_names_the_package():
    with pytest.raises(SceneAssetError, match="gym-aloha"):
        assets.gym_aloha_asset("no_such_scene.xml")


def test_stepping_before_reset_is_refused():
    with make_env("aloha_transfer_cube") as env, pytest.raises(EpisodeEndedError, match="reset"):
        env.advance_to(0.02)


def test_unknown_env_name():
    with pytest.raises(ValueError, match="aloha_transfer_cube"):
        make_env("aloha_folding")
