"""Franka env: kinematics vs the example-robot-data URDF, servos, gripper mapping, scripted pick and lift."""

from __future__ import annotations

import numpy as np
import pytest
from scripted import franka_pick

from uttg_collect.envs.assets import panda_urdf_path
from uttg_collect.envs.franka import HOME_ARM


def _pin_model():
    import pinocchio  # locked (example-robot-data / pin): a plain import, never a skip

    model = pinocchio.buildModelFromUrdf(str(panda_urdf_path()))  # kinematics only: meshes are not loaded
    return pinocchio, model, model.createData()


def test_arm_kinematics_match_the_urdf_within_a_tenth_of_a_millimetre(franka):
    import mujoco

    pinocchio, model, data = _pin_model()
    rng = np.random.default_rng(0)
    lower, upper = franka.action_lower[:7], franka.action_upper[:7]
    # MJCF "attachment" = URDF panda_link8 (flange) turned 135 deg about its z axis
    c, s = np.cos(3 * np.pi / 4), np.sin(3 * np.pi / 4)
    flange_to_attachment = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    for _ in range(5):
        q = rng.uniform(lower, upper)
        franka.data.qpos[:7] = q
        mujoco.mj_kinematics(franka.model, franka.data)
        q_pin = np.zeros(model.nq)
        q_pin[:7] = q
        pinocchio.forwardKinematics(model, data, q_pin)
        pinocchio.updateFramePlacements(model, data)
        link7 = data.oMf[model.getFrameId("panda_link7")]
        flange = data.oMf[model.getFrameId("panda_link8")]
        body7, attachment = franka.data.body("link7"), franka.data.body("attachment")
        assert np.linalg.norm(link7.translation - body7.xpos) < 1e-4
        np.testing.assert_allclose(link7.rotation, body7.xmat.reshape(3, 3), atol=1e-6)
        assert np.linalg.norm(flange.translation - attachment.xpos) < 1e-4
        np.testing.assert_allclose(flange.rotation @ flange_to_attachment, attachment.xmat.reshape(3, 3), atol=1e-6)


def test_joint_limits_match_the_urdf(franka):
    _, model, _ = _pin_model()
    np.testing.assert_allclose(franka.action_lower[:7], model.lowerPositionLimit[:7], atol=1e-4)
    np.testing.assert_allclose(franka.action_upper[:7], model.upperPositionLimit[:7], atol=1e-4)


def test_servos_hold_the_home_pose_and_track_a_step(franka):
    obs = franka.reset(seed=0)
    np.testing.assert_allclose(obs.qpos[:7], HOME_ARM)
    assert obs.qpos[7] == pytest.approx(1.0, abs=0.01)
    franka.advance_to(1.0)
    np.testing.assert_allclose(franka.observe(render=False).qpos[:7], HOME_ARM, atol=1e-3)
    target = franka.home_action
    target[0] += 0.2
    franka.step_until(2.0, target)
    assert franka.observe(render=False).qpos[0] == pytest.approx(target[0], abs=2e-3)


def test_gripper_closes_and_reports_normalized_opening(franka):
    franka.reset(seed=0)
    action = franka.home_action
    action[7] = 0.0
    franka.set_command(action)
    assert franka.data.ctrl[7] == pytest.approx(255.0)
    franka.advance_to(1.0)
    assert franka.observe(render=False).qpos[7] < 0.05


def test_reset_places_the_cube(franka):
    franka.reset(cube_pose=[0.55, -0.1, 0.02, 1, 0, 0, 0])
    np.testing.assert_allclose(franka.object_state(), [0.55, -0.1, 0.02, 1, 0, 0, 0])
    franka.reset(seed=3)
    pose = franka.scene_state()["cube_pose"]
    assert 0.4 <= pose[0] <= 0.6 and -0.15 <= pose[1] <= 0.15


@pytest.mark.parametrize("rate", [200.0, 500.0])
def test_scripted_pick_lifts_and_holds(franka, rate):
    franka.reset(seed=1)
    status = franka_pick(franka, franka.scene_state()["cube_pose"], rate)
    assert status.success and status.max_reward == 4
    assert franka.cube_height() > 0.1


def test_scripted_pick_fails_when_the_cube_is_elsewhere(franka):
    franka.reset(cube_pose=[0.5, 0.12, 0.02])
    status = franka_pick(franka, [0.5, -0.05, 0.02, 1, 0, 0, 0], 200.0)
    assert not status.success and status.max_reward < 2
    assert franka.cube_height() < 0.01


def test_lift_without_hold_is_not_success():
    from uttg_collect.envs.franka import FrankaEnv

    with FrankaEnv(hold_s=10.0) as env:
        env.reset(seed=1)
        status = franka_pick(env, env.scene_state()["cube_pose"], 200.0)
        assert status.max_reward == 3 and not status.success
