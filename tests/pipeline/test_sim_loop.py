"""Episodes on the simulated clock: frames at the dataset fps, action = command at frame time, the ALOHA and
Franka scripted tasks solved through IK + UTTG, a dying source brought to rest."""

from __future__ import annotations

import math

import numpy as np
import pytest

import uttg_collect.envs  # noqa: F401  (headless GL before mujoco)
from tests.pipeline.helpers import WaveSource
from uttg_collect.pipeline.episode import EpisodeSpec
from uttg_collect.pipeline.episode_loop import run_episode
from uttg_collect.pipeline.frames import ListSink
from uttg_collect.pipeline.rig import Rig, RigConfig
from uttg_collect.settings import GeneratorSettings
from uttg_collect.sources.scripted.operator import ScriptedSource


def _rig(source, **kwargs) -> Rig:
    rig = Rig(RigConfig(**kwargs), source)
    rig.open_source(lambda: 0.0)
    return rig


@pytest.fixture
def aloha_home():
    from uttg_collect.kinematics import load_robot

    return load_robot("aloha").home_action


def test_frames_follow_the_dataset_fps_not_the_io_rates(aloha_home) -> None:
    source = WaveSource(aloha_home, rate_hz=25.0, duration_s=5.0)
    rig = _rig(
        source,
        robot="aloha",
        fps=30,
        generator=GeneratorSettings(rate_out=200.0),
        cameras=("top",),
        width=64,
        height=48,
    )
    sink = ListSink()
    try:
        result = run_episode(rig, EpisodeSpec(0, 0, time_limit_s=1.0), sink)
    finally:
        rig.close()
    assert result.reason == "time limit" and result.frames == 30 == len(sink.frames)
    assert [f.index for f in sink.frames] == list(range(30))
    assert np.allclose([f.t for f in sink.frames], np.arange(30) / 30)
    assert sink.frames[5].images["top"].shape == (48, 64, 3) and sink.frames[5].images["top"].dtype == np.uint8
    t, q = result.log.commands()
    assert np.allclose(np.diff(t), 1 / 200)
    for frame in sink.frames[1:]:
        tick = np.searchsorted(t, frame.t + 1e-9) - 1  # the last output tick at or before the frame
        assert np.allclose(frame.action, np.clip(q[tick], rig.env.action_lower, rig.env.action_upper), atol=1e-6)
    assert not np.allclose(sink.frames[-1].state, sink.frames[0].state)  # measured joints move


def test_a_dying_source_brings_the_command_to_rest_and_ends_the_episode(aloha_home) -> None:
    source = WaveSource(aloha_home, amplitude=0.3, duration_s=10.0, fail_at=0.6)
    rig = _rig(source, robot="aloha", cameras=(), tail_s=0.2)
    try:
        result = run_episode(rig, EpisodeSpec(0, 0, time_limit_s=8.0))
    finally:
        rig.close()
    assert result.reason.startswith("source failed: test source unplugged")
    t, q = result.log.commands()
    assert t[-1] < 5.0
    assert np.abs(q[-1] - q[-2]).max() < 1e-6  # at rest
    velocity = np.abs(np.diff(q[:, :6], axis=0)) * 200
    assert velocity.max() <= math.pi * 1.001  # the stop stayed within the velocity limit


@pytest.mark.parametrize("robot", ["aloha", "franka"])
def test_scripted_task_is_solved_through_ik_and_uttg(robot: str) -> None:
    rig = _rig(ScriptedSource(25.0), robot=robot, cameras=())
    try:
        result = run_episode(rig, EpisodeSpec(0, seed=1, time_limit_s=25.0))
    finally:
        rig.close()
    assert result.success, f"{robot}: max reward {result.max_reward}, {result.reason}"
    assert result.reason == "source finished"
    rows = result.log.inputs
    assert rows and all(r.target is not None for r in rows)
    assert np.nanpercentile([r.ik_pos_err_mm for r in rows], 95) < 15.0
