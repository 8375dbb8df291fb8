"""Spec §7 metric sanity (H15)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uttg_collect import metrics
from uttg_collect.trajectory.limits import JointLimits


def test_delayed_copy_gives_its_delay_and_no_error():
    dt = 1 / 200
    t = np.arange(0, 6, dt)
    u = np.column_stack([np.sin(1.3 * t), 0.5 * np.cos(0.7 * t)])
    lag = 0.035  # a whole number of output periods: the delayed copy is exact
    y = np.column_stack([np.interp(t - lag, t, u[:, j]) for j in range(2)])
    ref_t = np.arange(1.0, 4.0, 1 / 25)
    ref_q = np.column_stack([np.interp(ref_t, t, u[:, j]) for j in range(2)])
    res = metrics.latency(t, y, ref_t, ref_q, max_lag=0.3)
    assert res.latency == pytest.approx(lag, abs=0.0005)
    assert res.error < 1e-6
    assert res.error_lag0 > 0.01


def test_mav_of_constant_acceleration_and_sinusoid():
    dt = 1 / 500
    t = np.arange(0, 2, dt)
    assert metrics.mav((0.5 * 3.0 * t**2)[:, None], dt) == pytest.approx(3.0)
    a, w = 0.4, 2 * np.pi * 1.5
    y = (a * np.sin(w * np.arange(0, 4, dt)))[:, None]
    assert metrics.mav(y, dt) == pytest.approx(2 / np.pi * a * w**2, rel=0.01)


def test_jerk_rms_of_cubic():
    dt = 1 / 200
    t = np.arange(0, 1, dt)
    assert metrics.jerk_rms((2.0 * t**3)[:, None], dt) == pytest.approx(12.0)


def test_limit_violations_count_each_kind():
    lim = JointLimits([-1.0], [1.0], [1.0], [10.0], [1000.0])
    dt = 0.01
    smooth = (0.4 * np.sin(np.arange(0, 3, dt)))[:, None]
    assert metrics.limit_violations(smooth, dt, lim) == 0
    step = np.zeros((50, 1))
    step[25:] = 0.5
    assert metrics.limit_violations(step, dt, lim) > 0
    out_of_range = smooth + 0.8
    assert metrics.limit_violations(out_of_range, dt, lim) > 0
    assert metrics.nonfinite(np.array([[np.nan], [0.0], [np.inf]])) == 2


def test_feasible_samples_exclude_a_fast_window_and_only_it():
    t = np.arange(0.0, 4.0, 0.04)
    slope = np.where((t >= 2.0) & (t < 2.4), 3.0, 0.5)  # 3 rad/s for 0.4 s, against a 1 rad/s limit
    q = np.concatenate([[0.0], np.cumsum(slope[:-1] * np.diff(t))])[:, None]
    ok = metrics.feasible_samples(t, q, np.array([1.0]), np.array([np.inf]))
    # central differences: inside the window 3 rad/s; on its edges (0.5 + 3) / 2 = 1.75 rad/s
    fast = (t > 2.0 - 0.04 + 1e-9) & (t < 2.4 + 0.04 - 1e-9)
    assert ok.tolist() == (~fast & (np.arange(len(t)) > 0) & (np.arange(len(t)) < len(t) - 1)).tolist()


def test_feasible_samples_acceleration_is_exact_for_parabolas():
    t = np.array([0.0, 0.1, 0.25, 0.3, 0.5, 0.55])  # uneven stamps
    q = np.column_stack([2.0 * t**2, -0.5 * t**2])  # accelerations 4 and -1 rad/s²
    assert metrics.feasible_samples(t, q, np.array([9.0, 9.0]), np.array([4.0 + 1e-9, 1.0 + 1e-9]))[1:-1].all()
    assert not metrics.feasible_samples(t, q, np.array([9.0, 9.0]), np.array([3.9, 9.0])).any()
    assert not metrics.feasible_samples(t, q, np.array([9.0, 9.0]), np.array([9.0, 0.9])).any()


def test_feasible_tracking_errors_in_score_run():
    from uttg_collect.evaluation.stream import FollowerRun, score_run

    rate_out = 200.0
    out_t = np.arange(0.0, 6.0 + 1e-9, 1 / rate_out)
    fast = (out_t >= 3.0) & (out_t < 3.5)
    slope = np.where(fast, 2.0, 0.0)  # above the 1 rad/s velocity limit only inside [3, 3.5) s
    u = np.concatenate([[0.0], np.cumsum(slope[:-1]) / rate_out])
    ref_t = np.arange(0.0, 6.0 + 1e-9, 1 / 25)
    ref_q = np.interp(ref_t, out_t, u)[:, None]
    y = u.copy()
    y[fast] -= 0.05  # the output is off by 50 mrad only where the operator is too fast for the robot
    lim = JointLimits([-10.0], [10.0], [1.0], [10.0], [1e9])  # the window's edges break the acceleration limit
    score = score_run(FollowerRun(out_t, y[:, None], np.zeros(0), 0), ref_t, ref_q, rate_out, lim, np.array([0]))
    assert score.latency_ms < 40.0
    assert score.tracking_error_lag0 > 1e-3  # the window counts in the plain error
    assert score.tracking_error_feasible == pytest.approx(0.0, abs=1e-12)
    assert score.tracking_error_lag0_feasible == pytest.approx(0.0, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.1, 2.0), st.floats(0.5, 6.0), st.floats(1.0, 3.0))
def test_feasible_samples_grow_with_the_limits(amplitude, omega, factor):
    t = np.arange(0.0, 3.0, 0.02)
    q = (amplitude * np.sin(omega * t))[:, None]
    v, a = np.array([amplitude * omega]), np.array([amplitude * omega**2])
    tight = metrics.feasible_samples(t, q, 0.7 * v, 0.7 * a)
    loose = metrics.feasible_samples(t, q, factor * 0.7 * v, factor * 0.7 * a)
    assert np.all(loose >= tight)  # raising a limit never excludes a sample
    # within its own peak speed and acceleration a sinusoid is feasible everywhere but the two ends
    assert metrics.feasible_samples(t, q, 1.01 * v, 1.01 * a)[1:-1].all()
