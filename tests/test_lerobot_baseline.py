"""``lerobot-linear``: LeRobot's ActionInterpolator behind the Follower interface, against the class used directly."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import torch
from lerobot.utils.action_interpolator import ActionInterpolator

from tests.trajectory.streams import bounded_limits, drive
from uttg_collect.lerobot_baseline import LeRobotLinear, lerobot_multiplier
from uttg_collect.methods import UnknownMethodError, make_follower


def ramp(t: float) -> np.ndarray:
    return np.array([0.3 * t, -0.2 * t])


def sine(t: float) -> np.ndarray:
    return np.array([0.5 * np.sin(2 * np.pi * 0.7 * t), 0.3 * np.cos(2 * np.pi * 1.3 * t)])


def run_ticks(spec, rate_in, rate_out, signal, arrivals=None, seconds=2.0, start=None):
    """Sample the follower at every output tick, pushing each sample when its arrival time is reached."""
    follower = make_follower(spec, bounded_limits(2), rate_in, rate_out)
    stamps = np.arange(0.0, seconds, 1 / rate_in)
    arrivals = stamps if arrivals is None else arrivals
    ticks = np.arange(int(seconds * rate_out) + 20) / rate_out
    follower.reset(0.0, signal(0.0) if start is None else start)
    out, k = [], 0
    for t in ticks:
        while k < len(stamps) and arrivals[k] <= t + 1e-12:
            follower.push(stamps[k], signal(stamps[k]))
            k += 1
        out.append(follower.state(t))
    return follower, ticks, np.array(out)


def lerobot_loop(multiplier, ticks, rate_in, signal, start, seconds=2.0):
    """LeRobot's rollout loop by hand (send_next_action): refill when asked and an action is there, send get()."""
    interpolator = ActionInterpolator(multiplier=multiplier)
    sent = torch.tensor(start, dtype=torch.float64)
    newest, taken = None, -1
    out = []
    for t in ticks:
        k = min(int(np.floor(t * rate_in + 1e-9)), len(np.arange(0.0, seconds, 1 / rate_in)) - 1)  # newest arrived
        if k > taken:
            newest = torch.tensor(signal(k / rate_in), dtype=torch.float64)
        if interpolator.needs_new_action() and newest is not None:
            interpolator.add(newest)
            newest, taken = None, k
        action = interpolator.get()
        if action is not None:
            sent = action
        out.append(sent.numpy().copy())
    return np.array(out)


@pytest.mark.parametrize(
    ("rate_in", "rate_out", "expected"), [(25, 200, 8), (30, 200, 7), (10, 200, 20), (200, 100, 1), (60, 200, 3)]
)
def test_multiplier_is_the_rounded_rate_ratio(rate_in, rate_out, expected):
    assert lerobot_multiplier(rate_in, rate_out) == expected
    assert make_follower("lerobot-linear", bounded_limits(), rate_in, rate_out).multiplier == expected


@pytest.mark.parametrize(("rate_in", "rate_out"), [(25, 200), (30, 200), (10, 100)])
@pytest.mark.parametrize("signal", [ramp, sine])
def test_equals_lerobots_class_called_directly(rate_in, rate_out, signal):
    start = np.array([0.4, -0.1])  # not the first sample: LeRobot jumps to its first action
    _, ticks, states = run_ticks("lerobot-linear", rate_in, rate_out, signal, start=start)
    expected = lerobot_loop(lerobot_multiplier(rate_in, rate_out), ticks, rate_in, signal, start)
    np.testing.assert_allclose(states[:, 0], expected, rtol=0, atol=1e-15)
    assert np.array_equal(states[0, 0], signal(0.0))  # the first action is sent as it is, no ramp from start


@pytest.mark.parametrize(("rate_in", "rate_out"), [(25, 200), (10, 200), (50, 200)])
@pytest.mark.parametrize("signal", [ramp, sine])
def test_integer_ratio_is_linear_one_output_tick_earlier(rate_in, rate_out, signal):
    _, _, lerobot = run_ticks("lerobot-linear", rate_in, rate_out, signal)
    _, _, linear = run_ticks("linear", rate_in, rate_out, signal)
    np.testing.assert_allclose(lerobot[:-1, 0], linear[1:, 0], rtol=0, atol=1e-12)
    # the ramp's slope inside each ramp (at its last tick LeRobot still reports the slope that led there, linear
    # already the next one), after LeRobot's first action (sent without a ramp) and before the stream ends
    m, last = rate_out // rate_in, int(1.8 * rate_out)
    inside = np.arange(m, last)
    inside = inside[inside % m != m - 1]
    np.testing.assert_allclose(lerobot[inside, 1], linear[inside + 1, 1], rtol=0, atol=1e-9)
    if signal is ramp:  # same tick: one output period of the ramp's motion apart
        np.testing.assert_allclose(
            np.abs(lerobot[:, 0] - linear[:, 0]).max(axis=0), np.array([0.3, 0.2]) / rate_out, rtol=1e-9
        )


def test_non_integer_ratio_differs_from_linear():
    """30 -> 200 Hz: LeRobot ramps over 7 ticks (35 ms) per 33 ms sample, so it lags and then skips a sample."""
    follower, _, lerobot = run_ticks("lerobot-linear", 30, 200, ramp)
    _, _, linear = run_ticks("linear", 30, 200, ramp)
    assert np.abs(lerobot[:, 0] - linear[:, 0]).max() > 0.3 * 2 / 200  # more than two output ticks of motion
    assert follower.skipped > 0


def test_holds_the_last_action_at_rest():
    follower, _, states = run_ticks("lerobot-linear", 25, 200, sine, seconds=1.0)
    np.testing.assert_allclose(states[-5:, 0], np.tile(sine(0.96), (5, 1)), atol=1e-15)
    assert np.all(states[-5:, 1:] == 0.0)


def test_state_between_ticks_is_the_latest_ticks_command():
    """Sampled at 1 kHz (drive), the command changes only on the 200 Hz grid and matches the per-tick run."""
    limits = bounded_limits(2)
    events = [(k / 25, sine(k / 25)) for k in range(25)]
    fast = LeRobotLinear(limits, 25, 200)
    fast.reset(0.0, sine(0.0))
    times, states = drive(fast, events, 1.0, rate=1000.0)
    per_tick = LeRobotLinear(limits, 25, 200)
    per_tick.reset(0.0, sine(0.0))
    _, ticked = drive(per_tick, events, 1.0, rate=200.0)
    np.testing.assert_allclose(states[::5, 0], ticked[:, 0], atol=1e-15)
    assert np.all(states[1::5, 0] == states[::5, 0])


def test_takes_no_parameters():
    with pytest.raises(UnknownMethodError):
        make_follower("lerobot-linear:multiplier=4", bounded_limits(), 25, 200)


def test_trajectory_package_and_other_methods_do_not_import_lerobot():
    code = (
        "import sys; import numpy as np; from uttg_collect.methods import make_follower; "
        "from uttg_collect.trajectory.limits import JointLimits; one = np.ones(2); "
        "make_follower('oneeuro:beta=16', JointLimits(-one, one, one, one, one), 25, 200); "
        "assert not any(m.split('.')[0] == 'lerobot' for m in sys.modules), 'lerobot imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
