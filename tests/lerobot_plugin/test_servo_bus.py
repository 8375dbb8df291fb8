"""``uttg_servo`` in front of the fake serial-bus robot: what the motors really receive.

Each test runs the servo process (the fake robot inside it logs every write with its time stamp), drives
it the way LeRobot's loop does (``get_observation``, ``send_action`` at 30 Hz), and checks the written stream:
its rate, its smoothness and limits, the watchdog's rest, a bus error mid-episode, a disconnect while moving.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from tests.lerobot_plugin.config_fake_bus_robot import FakeBusRobotConfig
from uttg_collect.lerobot_plugin.servo import ServoStoppedError, UttgServo, UttgServoConfig
from uttg_collect.settings import GeneratorSettings

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

RATE_OUT = 200.0
RATE_IN = 30.0
WATCHDOG_S = 0.3
#: an action feeds the watchdog when the planner process has taken it: up to a planner lookahead later
FEED_DELAY_S = 0.03


def _servo(tmp_path, **inner) -> UttgServo:
    config = UttgServoConfig(
        inner=FakeBusRobotConfig(log_path=str(tmp_path / "writes.npz"), calibration_dir=tmp_path, **inner),
        robot_model="franka",
        generator=GeneratorSettings(mode="fast", rate_out=RATE_OUT, watchdog_s=WATCHDOG_S),
        rate_in=RATE_IN,
        calibration_dir=tmp_path,
    )
    return UttgServo(config)


def _drive(robot: UttgServo, seconds: float, amplitude: float = 0.4, hz: float = 0.5) -> list[float]:
    """LeRobot's loop: observe, then send a sine on joints 1 and 2 around the measured start; send times."""
    keys = list(robot.action_features)
    start = np.array([robot.get_observation()[k] for k in keys])
    t0, sent = time.perf_counter(), []
    for i in range(int(seconds * RATE_IN)):
        robot.get_observation()
        target = start.copy()
        target[[0, 1]] += amplitude * np.sin(2 * np.pi * hz * i / RATE_IN)
        sent.append(time.perf_counter())
        robot.send_action(dict(zip(keys, target, strict=True)))
        time.sleep(max(0.0, t0 + (i + 1) / RATE_IN - time.perf_counter()))
    return sent


def _model():
    from uttg_collect.kinematics import load_robot

    return load_robot("franka")


def test_the_motors_receive_a_smooth_stream_at_the_output_rate_that_comes_to_rest_when_actions_stop(tmp_path):
    from uttg_collect.metrics import limit_violations

    robot = _servo(tmp_path)
    robot.connect()
    try:
        sent = _drive(robot, 4.0)
        time.sleep(1.5)  # no send_action: the watchdog's stall
        resumed = time.perf_counter()
        again = _drive(robot, 2.5)  # the actions come back: planned from the rest position
        stats = robot.servo_stats()
    finally:
        robot.disconnect()
    log = np.load(tmp_path / "writes.npz")
    t, q = log["t"], log["goal"]
    assert stats["error"] is None and stats["counters"]["guard_acted"] == 0
    assert stats["inputs"].get("accepted", 0) == len(sent) + len(again)

    # rate: one write per tick, one tick apart
    dt = 1.0 / RATE_OUT
    span = t[-1] - t[0]
    assert abs((len(t) - 1) / span - RATE_OUT) < 0.01 * RATE_OUT
    gaps = np.diff(t)
    # most writes one period apart (the shared 2-core VM delays some wake-ups by a period: 94 % in one run)
    assert np.mean(np.abs(gaps - dt) < 0.5 * dt) > 0.9

    # C2 within the limits, inside the position range (finite differences of what the motors received)
    limits = _model().action_limits()
    contiguous = np.split(q, np.flatnonzero(gaps > 1.5 * dt) + 1)
    assert sum(limit_violations(part, dt, limits) for part in contiguous if len(part) > 4) == 0
    assert np.all(q >= limits.lower - 1e-9) and np.all(q <= limits.upper + 1e-9)
    assert np.ptp(q[:, 0]) > 0.6  # it did follow the sine

    # watchdog: once no action came for watchdog_s, the command stops within the time the limits allow
    # (from the state it had then) and holds; never beyond a position limit (checked above)
    stall = sent[-1] + WATCHDOG_S + FEED_DELAY_S
    i = int(np.searchsorted(t, stall))
    v = (q[i] - q[i - 1]) / dt
    a = (q[i] - 2 * q[i - 1] + q[i - 2]) / dt**2
    stop_s = float(
        np.max(np.abs(v) / limits.acceleration + np.abs(a) / limits.jerk + 2 * limits.acceleration / limits.jerk)
    )
    pause = (t > stall) & (t < resumed)
    moving = np.flatnonzero(np.max(np.abs(np.diff(q[pause], axis=0)), axis=1) > 1e-9)
    rest_at = t[pause][moving[-1] + 1] if moving.size else stall
    # the watchdog's stop, or the input-loss rule that brings the plan to rest first (whichever fires first)
    assert stats["watchdog_stops"] <= 1
    assert rest_at <= stall + stop_s + dt, (rest_at - stall, stop_s)
    assert rest_at < resumed - 0.5  # and it held until the actions came back
    # which it followed again (C2 across: checked above): more than half a period of the sine after the first
    # 0.5 s (a CI run at load 5 measured 0.28 rad over the 1 s this window had before)
    assert np.ptp(q[t > resumed + 0.5][:, 0]) > 0.4


def test_disconnect_while_moving_stops_the_servo_before_the_robot_disconnects(tmp_path):
    robot = _servo(tmp_path, max_relative_target=0.05)
    robot.connect()
    _drive(robot, 1.5, amplitude=0.5, hz=1.0)  # fast: the arm is moving when disconnect comes
    robot.disconnect()
    assert not robot.is_connected
    log = np.load(tmp_path / "writes.npz")
    t, goal, present = log["t"], log["goal"], log["present"]
    assert len(t) > 200 and t[-1] < float(log["t_disconnect"])
    assert np.abs(goal[-1] - goal[-2]).max() > 1e-5  # it was moving at the last write
    assert np.abs(goal - present).max() <= 0.05 + 1e-9  # the inner robot's own max_relative_target applied


def test_a_bus_error_stops_the_servo_and_the_next_send_action_says_why(tmp_path):
    robot = _servo(tmp_path, fail_at_write=300)
    robot.connect()
    keys = list(robot.action_features)
    home = np.array([robot.get_observation()[k] for k in keys])
    try:
        deadline = time.monotonic() + 10.0
        with pytest.raises(ServoStoppedError, match="There is no status packet") as raised:
            while time.monotonic() < deadline:
                robot.send_action(dict(zip(keys, home + 0.05, strict=True)))
                time.sleep(1 / RATE_IN)
        assert "reconnect" in str(raised.value)
        with pytest.raises(ServoStoppedError):  # and every later one
            robot.send_action(dict(zip(keys, home, strict=True)))
        stats = robot.servo_stats()
        assert stats["writes"] == 300 and "failed a write" in stats["error"]
        assert set(robot.get_observation()) >= set(keys)  # observations still work: the robot can be inspected
    finally:
        robot.disconnect()
    assert len(np.load(tmp_path / "writes.npz")["t"]) == 300  # not one write after the failure


EXIT_WITHOUT_DISCONNECT = """
import sys
from tests.lerobot_plugin.test_servo_bus import _servo
from pathlib import Path
robot = _servo(Path(sys.argv[1]))
robot.connect()
robot.send_action({key: robot.get_observation()[key] for key in robot.action_features})
raise RuntimeError("the caller fails after connect (as lerobot-rollout's dataset-name check does)")
"""


def test_a_caller_that_fails_without_disconnect_still_exits_and_stops_the_servo(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    result = subprocess.run(
        [sys.executable, "-c", EXIT_WITHOUT_DISCONNECT, str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=root,
        timeout=120,  # before the exit hook, multiprocessing waited for the servo process forever
    )
    assert result.returncode == 1 and "the caller fails after connect" in result.stderr
    assert "exiting without disconnect()" in result.stderr
    assert (tmp_path / "writes.npz").is_file()  # the fake robot saves its log when it disconnects
