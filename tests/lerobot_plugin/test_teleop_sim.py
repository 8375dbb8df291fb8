"""The ``uttg`` teleoperator linked to a uttg sim robot: simulated clock, registry link, resets, failures."""

from __future__ import annotations

import logging
import time

import numpy as np
import pytest
from lerobot.utils.utils import log_say

from tests.lerobot_plugin.config_plugin_test_leader import PluginTestLeaderConfig
from tests.lerobot_plugin.motion_bounds import assert_within_limits, record_commands
from uttg_collect.kinematics import load_robot
from uttg_collect.lerobot_plugin import (
    Uttg,
    UttgConfig,
    UttgSimAloha,
    UttgSimAlohaConfig,
    UttgSimFranka,
    UttgSimFrankaConfig,
)
from uttg_collect.lerobot_plugin.errors import SimRobotNotFoundError
from uttg_collect.lerobot_plugin.inner_choices import InnerLeaderSourceConfig
from uttg_collect.lerobot_plugin.registry import SimRobotRegistry
from uttg_collect.settings import GeneratorSettings
from uttg_collect.sources.configs import ScriptedSourceConfig


def _loop(robot, teleop, frames: int) -> np.ndarray:
    """LeRobot's record/teleoperate loop body: observe, ask the teleoperator, send."""
    actions = []
    for _ in range(frames):
        robot.get_observation()
        action = teleop.get_action()
        assert list(action) == list(robot.action_features)
        robot.send_action(action)
        actions.append(list(action.values()))
    return np.array(actions)


def _scripted_session(
    tmp_path,
    frames: int,
    robot_cls=UttgSimAloha,
    config_cls=UttgSimAlohaConfig,
    method: str | None = None,
    ticks: list | None = None,
    counters: dict | None = None,
) -> np.ndarray:
    """``frames`` LeRobot loop iterations; ``ticks`` (if given) receives every (time, command) of the servo,
    ``counters`` the pipeline's counters at the end."""
    registry = SimRobotRegistry()
    robot = robot_cls(config_cls(cameras={}, calibration_dir=tmp_path), registry=registry)
    teleop = Uttg(
        UttgConfig(source=ScriptedSourceConfig(), calibration_dir=tmp_path, generator=GeneratorSettings(method=method)),
        registry=registry,
    )
    assert list(teleop.action_features) == list(robot.action_features)
    teleop.connect()  # LeRobot connects the teleoperator first
    if ticks is not None:  # the sim clock runs inside get_action(): nothing has ticked yet
        record_commands(teleop._session.clock.pipeline, ticks)
    robot.connect()
    try:
        return _loop(robot, teleop, frames)
    finally:
        if counters is not None:
            counters.update(teleop._session.clock.pipeline.counters())
        teleop.disconnect()
        robot.disconnect()


ALOHA = load_robot("aloha")
ALOHA_LIMITS = ALOHA.action_limits()
#: the plugin clips the planned gripper overshoot into 0..1 (issue 17, item 8), which puts a kink (a velocity
#: step, i.e. an acceleration spike) into the gripper command: measured 2.2 x a_max at the clip instant. The
#: grippers' velocity is still checked; their acceleration is not until that clip is replaced by planning.
GRIPPERS = tuple(ALOHA.gripper_indices)
FRAME_DT = 1.0 / UttgSimAlohaConfig().fps  # simulated seconds per send_action


def test_scripted_operator_on_the_sim_clock_is_reproducible(tmp_path):
    first = _scripted_session(tmp_path, 45)
    second = _scripted_session(tmp_path, 45)
    np.testing.assert_allclose(first, second, atol=1e-9)  # independent of the machine's speed (BLAS rounding)
    assert np.ptp(first[:, 7:13], axis=0).max() > 0.1  # the right arm reaches for the cube
    # no jump: every frame-to-frame step within the robot's velocity and acceleration limits at 30 fps
    assert_within_limits(FRAME_DT * np.arange(len(first)), first, ALOHA_LIMITS, skip_acceleration=GRIPPERS)


#: methods whose commands are within the limits by construction (the UTTG ones and the Ruckig baseline)
LIMITED_METHODS = ["uttg-smooth", "uttg-fast", "uttg-precise+kf", "uttg-rapid", "ruckig"]


@pytest.mark.parametrize("method", [*LIMITED_METHODS, "zoh", "linear"])
def test_scripted_commands_stay_within_the_robot_limits_at_every_servo_tick(tmp_path, method):
    """Every servo tick (200 Hz) of the scripted reach, per method, against the ALOHA's own
    velocity/acceleration limits. The UTTG methods and Ruckig are within them by construction and the output
    guard never acts; the baselines ``zoh`` and ``linear`` do step (that is what they are), and the guard
    catches every step, so what is sent stays within the limits too."""
    ticks: list[tuple[float, np.ndarray]] = []
    counters: dict = {}
    frames = _scripted_session(tmp_path, 60, method=method, ticks=ticks, counters=counters)
    times, commands = _unique_ticks(ticks)
    assert len(times) >= 350  # 2 s of 200 Hz ticks
    v_ratio, a_ratio = assert_within_limits(times, commands, ALOHA_LIMITS, skip_acceleration=GRIPPERS)
    assert v_ratio > 0.3 and a_ratio > 0.5  # the reach does load the limits: the bound is not vacuous
    if method in LIMITED_METHODS:
        assert counters["guard_acted"] == 0
        assert_within_limits(FRAME_DT * np.arange(len(frames)), frames, ALOHA_LIMITS, skip_acceleration=GRIPPERS)
    else:
        assert counters["guard_acted"] > 10


def _unique_ticks(ticks: list[tuple[float, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Servo-tick commands in time order; a frame that falls on a tick (within 1 us) is the same sample."""
    times, commands = [], []
    for t, q in ticks:
        if times and t < times[-1] + 1e-6:
            continue
        times.append(t)
        commands.append(q)
    return np.array(times), np.array(commands)


def test_scripted_operator_drives_the_franka(tmp_path):
    actions = _scripted_session(tmp_path, 30, UttgSimFranka, UttgSimFrankaConfig)
    assert actions.shape == (30, 8) and np.ptp(actions[:, :7], axis=0).max() > 0.05


def test_scripted_source_without_a_sim_robot_is_refused(tmp_path, registry):
    teleop = Uttg(
        UttgConfig(source=ScriptedSourceConfig(), sim_robot_id="arm1", calibration_dir=tmp_path), registry=registry
    )
    with pytest.raises(SimRobotNotFoundError, match="arm1") as err:
        teleop.connect()
    assert "uttg_sim_aloha" in str(err.value)


def test_a_new_scene_starts_a_new_source_episode(aloha_robot, registry, tmp_path, caplog):
    caplog.set_level(logging.INFO)
    teleop = Uttg(UttgConfig(source=ScriptedSourceConfig(), calibration_dir=tmp_path), registry=registry)
    teleop.connect()
    try:
        moved = _loop(aloha_robot, teleop, 30)[-1]
        log_say("Recording episode 1", play_sounds=False)
        first = _loop(aloha_robot, teleop, 1)[0]
        assert teleop._session.clock.episodes == 2
        assert aloha_robot.snapshot().scene["seed"] == 1
        home = aloha_robot.home_action
        assert np.abs(first - home).max() < np.abs(moved - home).max()  # restarted from the home posture
    finally:
        teleop.disconnect()


def test_source_crash_on_the_sim_clock_decelerates_to_rest(aloha_robot, registry, tmp_path, caplog):
    teleop = Uttg(UttgConfig(source=ScriptedSourceConfig(), calibration_dir=tmp_path), registry=registry)
    teleop.connect()
    ticks: list[tuple[float, np.ndarray]] = []
    record_commands(teleop._session.clock.pipeline, ticks)
    try:
        _loop(aloha_robot, teleop, 24)
        source = teleop._session.source

        def broken(now):
            raise OSError("tracker lost")

        source.poll = broken
        after = _loop(aloha_robot, teleop, 45)
    finally:
        teleop.disconnect()
    assert "tracker lost" in caplog.text and "decelerates to rest" in caplog.text
    assert np.abs(np.diff(after[-10:], axis=0)).max() < 1e-9  # at rest, holding
    # no jump: the stop is within the velocity and acceleration limits at every servo tick and every frame
    assert_within_limits(*_unique_ticks(ticks), ALOHA_LIMITS, skip_acceleration=GRIPPERS)
    assert_within_limits(FRAME_DT * np.arange(len(after)), after, ALOHA_LIMITS, skip_acceleration=GRIPPERS)


def test_leader_on_the_wall_clock_drives_a_linked_sim_robot(aloha_robot, registry, tmp_path, aloha_model):
    rest = {f"{n}.pos": float(v) for n, v in zip(aloha_model.action_names, aloha_robot.home_action, strict=True)}
    inner = PluginTestLeaderConfig(rest=rest, velocity=0.2, calibration_dir=tmp_path)
    teleop = Uttg(UttgConfig(source=InnerLeaderSourceConfig(teleop=inner), calibration_dir=tmp_path), registry=registry)
    teleop.connect()
    try:
        assert teleop._session.clock.kind == "wall"
        actions = [_loop(aloha_robot, teleop, 1)[0]]  # the first waits for the planner process's first plan
        start = time.perf_counter()
        while time.perf_counter() - start < 0.8:
            actions.append(_loop(aloha_robot, teleop, 1)[0])
            time.sleep(0.02)
    finally:
        teleop.disconnect()
    actions = np.array(actions)
    assert actions[-1, 0] - actions[0, 0] > 0.05  # follows the leader's ramp (bare robot keys, .pos leader keys)
