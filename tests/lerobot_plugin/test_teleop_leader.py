"""The ``uttg`` teleoperator around a (fake) LeRobot leader arm, on the wall clock, robot not a uttg sim."""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import draccus
import numpy as np
import pytest
from lerobot.teleoperators.config import TeleoperatorConfig

from tests.lerobot_plugin.config_plugin_test_leader import PluginTestLeaderConfig
from tests.lerobot_plugin.motion_bounds import assert_within_limits, record_commands
from uttg_collect.lerobot_plugin import Uttg, UttgConfig
from uttg_collect.lerobot_plugin.errors import KeyMismatchError
from uttg_collect.lerobot_plugin.inner_choices import InnerLeaderSourceConfig
from uttg_collect.settings import GeneratorSettings

SO101_KEYS = [
    "shoulder_pan.pos",
    "shoulder_lift.pos",
    "elbow_flex.pos",
    "wrist_flex.pos",
    "wrist_roll.pos",
    "gripper.pos",
]


def _teleop(tmp_path, registry, rest: dict[str, float], **leader) -> Uttg:
    inner = PluginTestLeaderConfig(rest=rest, calibration_dir=tmp_path / "leader", **leader)
    config = UttgConfig(
        source=InnerLeaderSourceConfig(teleop=inner, rate_hz=50.0),
        robot_model="aloha",
        calibration_dir=tmp_path / "uttg",
        generator=GeneratorSettings(watchdog_s=0.3),
    )
    return Uttg(config, registry=registry)


def _aloha_rest(model) -> dict[str, float]:
    return {f"{name}.pos": float(value) for name, value in zip(model.action_names, model.home_action, strict=True)}


def _sample(teleop: Uttg, seconds: float, period: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    stamps, values = [], []
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        action = teleop.get_action()
        stamps.append(time.perf_counter())
        values.append([action[k] for k in action])
        time.sleep(period)
    return np.asarray(stamps), np.asarray(values)


def _record_ticks(teleop: Uttg) -> list[tuple[float, np.ndarray]]:
    """Record every servo tick's command from now on; return once two are in (so every later
    ``get_action()`` answers a recorded command)."""
    ticks: list[tuple[float, np.ndarray]] = []
    record_commands(teleop._session.clock.pipeline, ticks)
    deadline = time.perf_counter() + 10.0
    while len(ticks) < 2 and time.perf_counter() < deadline:
        time.sleep(0.005)
    assert len(ticks) >= 2, "the servo thread did not tick"
    return ticks


def _assert_no_jump(ticks: list[tuple[float, np.ndarray]], values: np.ndarray, model) -> None:
    """No jump, judged where it would happen: every servo tick (on the servo's own time grid, which also
    covers a skip-ahead after a late tick) within the robot's velocity/acceleration limits, and every
    ``get_action()`` answer one of those tick commands. Grippers: velocity only (their command is clipped
    into 0..1, see ``test_teleop_sim.GRIPPERS``)."""
    times = np.array([t for t, _ in ticks])
    commands = np.array([q for _, q in ticks])
    assert len(times) > 50
    assert_within_limits(times, commands, model.action_limits(), skip_acceleration=tuple(model.gripper_indices))
    published = {q.tobytes() for q in commands}
    assert all(np.asarray(row, dtype=float).tobytes() in published for row in values)


def test_commands_follow_the_inner_teleoperator_keyed_like_the_robot(tmp_path, registry, aloha_model):
    rest = _aloha_rest(aloha_model)
    teleop = _teleop(tmp_path, registry, rest, amplitude=0.05)
    expected_keys = [f"{name}.pos" for name in aloha_model.action_names]
    assert list(teleop.action_features) == expected_keys
    assert all(t is float for t in teleop.action_features.values())
    teleop.connect()
    try:
        ticks = _record_ticks(teleop)
        assert list(teleop.get_action()) == expected_keys
        _, values = _sample(teleop, 1.2)
        leader = teleop._session.source.teleop
        t_leader = time.perf_counter() - leader._t0
        now = np.array([teleop.get_action()[k] for k in expected_keys])
    finally:
        teleop.disconnect()
    assert not teleop.is_connected
    base = np.array(list(rest.values()))
    errors = [
        np.max(np.abs(now - base - 0.05 * math.sin(2 * math.pi * (t_leader - lag))))
        for lag in np.linspace(0.0, 0.3, 61)
    ]
    assert np.all(np.isfinite(values))
    assert min(errors) < 0.01  # where the leader was a moment ago (the pipeline's latency, < 0.3 s)
    assert np.ptp(values[:, 0]) > 0.05  # it moved
    _assert_no_jump(ticks, values, aloha_model)


def test_inner_teleoperator_with_other_joints_is_refused_at_connect(tmp_path, registry):
    teleop = _teleop(tmp_path, registry, {key: 0.0 for key in SO101_KEYS})
    with pytest.raises(KeyMismatchError) as err:
        teleop.connect()
    message = str(err.value)
    assert "shoulder_pan.pos" in message and "left_waist.pos" in message and "joint_map" in message
    assert not teleop.is_connected


def test_dying_source_decelerates_to_rest_and_says_why(tmp_path, registry, aloha_model, caplog):
    rest = _aloha_rest(aloha_model)
    teleop = _teleop(tmp_path, registry, rest, velocity=0.3, fail_after_s=0.6)
    caplog.set_level(logging.INFO)
    teleop.connect()
    try:
        ticks = _record_ticks(teleop)
        stamps, values = _sample(teleop, 2.2)
        held = teleop.get_action()
    finally:
        teleop.disconnect()
    assert "input lost" in caplog.text and "stopped answering" in caplog.text and "USB cable pulled" in caplog.text
    t = stamps - stamps[0]
    # it followed the leader (0.3 rad/s for 0.6 s of the leader's own time) before it died; a travel, not a
    # speed in a wall-clock window, so a loaded CPU that delays the start does not fail it
    assert values[-1, 0] - rest[next(iter(rest))] > 0.1
    tail = values[t > 1.7]
    assert np.ptp(tail, axis=0).max() < 1e-9  # at rest and holding
    assert np.array([held[k] for k in held]) == pytest.approx(tail[-1], abs=1e-9)
    _assert_no_jump(ticks, values, aloha_model)  # decelerated within the limits, on any CPU load


@dataclass
class _Cli:
    teleop: TeleoperatorConfig


def test_cli_nests_a_lerobot_teleoperator_inside_uttg():
    cfg = draccus.parse(
        _Cli,
        args=[
            "--teleop.type=uttg",
            "--teleop.source.type=leader",
            "--teleop.source.teleop.type=uttg_plugin_test_leader",
            "--teleop.source.teleop.velocity=0.5",
            "--teleop.generator.mode=precise",
            "--teleop.generator.rate_out=500",
        ],
    )
    assert isinstance(cfg.teleop, UttgConfig)
    assert (
        cfg.teleop.source.type == "leader"
        and cfg.teleop.generator.mode == "precise"
        and cfg.teleop.generator.rate_out == 500
    )
    assert isinstance(cfg.teleop.source.teleop, PluginTestLeaderConfig) and cfg.teleop.source.teleop.velocity == 0.5


@pytest.mark.parametrize(
    "args", [["--teleop.source.type=bogus"], ["--teleop.source.type=leader", "--teleop.source.teleop.type=uttg"]]
)
def test_cli_unknown_inner_source_lists_the_valid_ones(args, capsys):
    with pytest.raises(SystemExit):
        draccus.parse(_Cli, args=["--teleop.type=uttg", *args])
    err = capsys.readouterr().err
    assert "invalid choice" in err
    if "bogus" in args[0]:
        assert all(name in err for name in ("scripted", "replay", "pose_stream", "leader"))
    else:
        assert "uttg_plugin_test_leader" in err and "'uttg'," not in err


def test_degree_units_convert_the_leader_in_and_the_command_out(tmp_path, registry, aloha_model):
    scale = np.where(np.isin(np.arange(14), aloha_model.gripper_indices), 100.0, 180.0 / math.pi)
    rest = {
        f"{n}.pos": float(v * s)
        for n, v, s in zip(aloha_model.action_names, aloha_model.home_action, scale, strict=True)
    }
    inner = PluginTestLeaderConfig(rest=rest, calibration_dir=tmp_path / "leader")
    teleop = Uttg(
        UttgConfig(
            source=InnerLeaderSourceConfig(teleop=inner),
            robot_model="aloha",
            units="degrees",
            calibration_dir=tmp_path / "uttg",
        ),
        registry=registry,
    )
    teleop.connect()
    try:
        time.sleep(0.3)
        action = teleop.get_action()
        planned = teleop._session.clock.command()  # before the unit conversion
    finally:
        teleop.disconnect()
    assert np.array(list(action.values())) == pytest.approx(np.array(list(rest.values())), abs=1e-6)
    assert planned == pytest.approx(aloha_model.home_action, abs=1e-9)  # the generator works in SI units
