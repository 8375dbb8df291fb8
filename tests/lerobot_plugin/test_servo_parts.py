"""``uttg_servo``'s parts that need no servo process: CLI parsing, refusals, key mapping, the watchdog's stop,
the image segments, the reads handed to the servo thread."""

from __future__ import annotations

import threading

import draccus
import numpy as np
import pytest
from lerobot.robots.config import RobotConfig
from lerobot.scripts.lerobot_teleoperate import TeleoperateConfig

from tests.lerobot_plugin.config_fake_bus_robot import FakeBusRobotConfig
from uttg_collect.lerobot_plugin import UttgSimAlohaConfig
from uttg_collect.lerobot_plugin.errors import KeyMismatchError, PluginConfigError
from uttg_collect.lerobot_plugin.servo import UttgServo, UttgServoConfig
from uttg_collect.lerobot_plugin.servo.bus_reads import BusReads
from uttg_collect.lerobot_plugin.servo.image_slots import IN_SLOT, ImageSlots
from uttg_collect.lerobot_plugin.servo.joint_keys import inner_action_keys
from uttg_collect.lerobot_plugin.servo.sim_inner import adapt_inner_config
from uttg_collect.lerobot_plugin.servo.watchdog_brake import WatchdogBrake
from uttg_collect.trajectory.limits import JointLimits


def test_lerobot_parses_uttg_servo_around_any_robot_without_nesting_it_in_itself():
    assert "uttg_servo" in RobotConfig.get_known_choices()
    config = draccus.parse(
        TeleoperateConfig,
        args=[
            "--robot.type=uttg_servo",
            "--robot.inner.type=uttg_sim_aloha",
            "--robot.inner.task=insertion",
            "--robot.generator.rate_out=250",
            "--robot.generator.mode=fast",
            "--teleop.type=uttg",
        ],
    )
    assert isinstance(config.robot, UttgServoConfig)
    assert config.robot.inner.type == "uttg_sim_aloha" and config.robot.inner.task == "insertion"
    assert config.robot.generator.rate_out == 250 and config.robot.generator.mode == "fast"
    with pytest.raises(SystemExit):  # the servo is not a robot the servo can drive
        draccus.parse(TeleoperateConfig, args=["--robot.type=uttg_servo", "--robot.inner.type=uttg_servo"])


def test_bad_servo_settings_are_refused_with_the_flag_to_change():
    with pytest.raises(PluginConfigError, match="--robot.inner.type"):
        UttgServoConfig()
    with pytest.raises(PluginConfigError, match="--robot.units"):
        UttgServoConfig(inner=FakeBusRobotConfig(), units="radians")
    with pytest.raises(PluginConfigError, match="--robot.rate_in"):
        UttgServoConfig(inner=FakeBusRobotConfig(), rate_in=0)


def test_a_robot_without_a_model_is_refused_before_the_servo_starts(tmp_path):
    robot = UttgServo(UttgServoConfig(inner=FakeBusRobotConfig(calibration_dir=tmp_path), calibration_dir=tmp_path))
    with pytest.raises(PluginConfigError, match="--robot.robot_model"):
        robot.connect()
    assert not robot.is_connected


def test_the_servo_describes_the_inner_robot_before_connect(tmp_path):
    robot = UttgServo(
        UttgServoConfig(
            inner=FakeBusRobotConfig(camera_size=(48, 64), calibration_dir=tmp_path),
            robot_model="franka",
            calibration_dir=tmp_path,
        )
    )
    assert list(robot.action_features)[0] == "joint1.pos" and len(robot.action_features) == 8
    assert robot.observation_features["cam"] == (48, 64, 3) and len(robot.cameras) == 1
    spec = robot.host_spec()
    assert spec.keys == tuple(robot.action_features) and spec.planner.rate_out == 200.0


def test_inner_keys_map_model_actions_bare_or_with_pos_and_refuse_others():
    assert inner_action_keys("x", ["a.pos", "b"], ["a", "b"]) == ("a.pos", "b")
    with pytest.raises(KeyMismatchError, match=r"not taken by the robot: \['c'\]; not in the model: \['z.pos'\]"):
        inner_action_keys("x", ["a.pos", "z.pos"], ["a", "c"])


def test_a_sim_inner_robot_steps_once_per_servo_tick():
    config = adapt_inner_config(UttgSimAlohaConfig(cameras={}, fps=30), 250.0)
    assert config.fps == 250 and config.rate_out == 250.0
    other = FakeBusRobotConfig()
    assert adapt_inner_config(other, 250.0) is other
    with pytest.raises(PluginConfigError, match="integer"):
        adapt_inner_config(UttgSimAlohaConfig(cameras={}), 212.5)


def _limits(n: int = 2, lower: float = -1.0, upper: float = 1.0) -> JointLimits:
    return JointLimits(np.full(n, lower), np.full(n, upper), np.full(n, 2.0), np.full(n, 10.0), np.full(n, 200.0))


def test_the_watchdog_stop_is_within_the_limits_joined_c2_and_holds():
    limits, dt = _limits(), 0.005
    brake = WatchdogBrake(limits, limits.lower, limits.upper)
    q, qd, qdd = np.array([0.0, 0.2]), np.array([1.5, -1.0]), np.array([3.0, 0.0])
    history = [q - 2 * qd * dt, q - qd * dt]  # the stream arriving at (q, qd) before the stall
    out = []
    for k in range(200):
        command, restart = brake.update(k * dt, q, (q, qd, qdd), stalled=True)
        assert restart is None
        out.append(command)
    stream = np.array(history + out)
    v = np.diff(stream, axis=0) / dt
    a = np.diff(stream, n=2, axis=0) / dt**2
    assert np.all(np.abs(v) <= limits.velocity * 1.001)
    assert np.all(np.abs(a[1:]) <= limits.acceleration * 1.001)
    assert brake.at_rest(199 * dt) and np.allclose(out[-1], out[-2])
    command, restart = brake.update(200 * dt, q, (q, qd, qdd), stalled=False)  # actions came back
    assert restart is not None and np.allclose(restart, out[-1]) and not brake.active


def test_a_stop_that_would_leave_the_position_range_is_not_taken():
    limits = _limits(upper=0.05)
    brake = WatchdogBrake(limits, limits.lower, limits.upper)
    q, state = np.zeros(2), (np.zeros(2), np.array([1.9, 0.0]), np.zeros(2))
    command, _ = brake.update(0.0, q, state, stalled=True)
    assert not brake.active and command is q  # the plan (inside the range by construction) runs out
    brake.update(0.005, q, state, stalled=True)
    assert not brake.active  # not retried during the same stall


def test_images_cross_through_their_shared_segments():
    servo = ImageSlots.for_features({"cam": (4, 6, 3), "joint.pos": float})
    lerobot = ImageSlots(servo.layout)
    try:
        frame = np.arange(72, dtype=np.uint8).reshape(4, 6, 3)
        packed = servo.pack({"cam": frame, "joint.pos": 0.5})
        assert packed["cam"] == IN_SLOT and packed["joint.pos"] == 0.5
        obs = lerobot.unpack(packed)
        assert np.array_equal(obs["cam"], frame)
        odd = np.zeros((2, 2, 3), dtype=np.uint8)  # not the declared shape: through the pipe as it is
        assert servo.pack({"cam": odd})["cam"] is odd
    finally:
        lerobot.close()
        servo.close()


def test_observation_reads_are_done_by_the_servo_thread_or_by_the_caller_once_it_stopped():
    reads = BusReads()
    running = threading.Event()
    running.set()
    stop = threading.Event()
    readers: list[str] = []

    def servo() -> None:
        while not stop.is_set():
            reads.serve(lambda: readers.append(threading.current_thread().name) or {"x": 1.0})
            stop.wait(0.005)

    thread = threading.Thread(target=servo, name="servo")
    thread.start()
    try:
        assert reads.read(lambda: {"x": 2.0}, running.is_set) == {"x": 1.0}
    finally:
        stop.set()
        thread.join()
    running.clear()
    assert reads.read(lambda: {"x": 2.0}, running.is_set) == {"x": 2.0}
    assert readers == ["servo"]


def test_lerobots_factory_finds_the_servo(tmp_path):
    from lerobot.robots import make_robot_from_config

    robot = make_robot_from_config(
        UttgServoConfig(
            inner=FakeBusRobotConfig(calibration_dir=tmp_path), robot_model="franka", calibration_dir=tmp_path
        )
    )
    assert isinstance(robot, UttgServo) and robot.robot_type == "uttg_servo" and not robot.is_connected
