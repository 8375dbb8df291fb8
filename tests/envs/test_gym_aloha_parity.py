"""Same physics as gym-aloha: the same actions from the same state give the same trajectory and reward.

gym-aloha's own task classes (dm_control) are the oracle here; the product never imports them.
"""

from __future__ import annotations

import numpy as np
from scripted import aloha_transfer

from uttg_collect.envs.aloha import AlohaEnv


class _Recorder:
    """Wraps an env to record the 50 Hz commands and the reward after each 20 ms."""

    def __init__(self, env: AlohaEnv) -> None:
        self.env = env
        self.actions: list[np.ndarray] = []

    def __getattr__(self, name):
        return getattr(self.env, name)

    def step_until(self, t_end, command):
        self.actions.append(np.asarray(command, dtype=float))
        return self.env.step_until(t_end, command)


def _gym_aloha_physics():
    from dm_control import mujoco as dm_mujoco  # locked (gym-aloha): a plain import, never a skip
    from dm_control.rl import control
    from gym_aloha.tasks import sim

    from uttg_collect.envs.assets import gym_aloha_asset

    class _NoImages(sim.TransferCubeTask):
        def get_observation(self, physics):  # gym-aloha renders 3 cameras here; the test needs none
            return {"qpos": self.get_qpos(physics)}

    physics = dm_mujoco.Physics.from_xml_path(str(gym_aloha_asset("bimanual_viperx_transfer_cube.xml")))
    env = control.Environment(physics, _NoImages(), float("inf"), control_timestep=0.02, flat_observation=False)
    return sim, env


def test_scripted_transfer_replays_identically_in_gym_aloha():
    sim, reference = _gym_aloha_physics()
    cube = np.array([0.0, 0.5, 0.05, 1.0, 0.0, 0.0, 0.0])
    with AlohaEnv() as env:
        env.reset(cube_pose=cube)
        recorder = _Recorder(env)
        aloha_transfer(recorder, believed_cube=cube, rate=50.0)
        ours_final = env.data.qpos.copy()
        ours_success = env.success
        # replay the recorded 50 Hz commands through gym-aloha's task (dm_control)
        sim.BOX_POSE[0] = cube
        reference.reset()
        rewards = [reference.step(a).reward for a in recorder.actions]
        np.testing.assert_allclose(reference.physics.data.qpos, ours_final, atol=1e-9)
        assert max(rewards) == env.max_reward == 4 and ours_success
        # and our env replaying the same commands reaches the same state again (determinism)
        env.reset(cube_pose=cube)
        for k, a in enumerate(recorder.actions):
            env.step_until((k + 1) * 0.02, a)
        np.testing.assert_array_equal(env.data.qpos, ours_final)
