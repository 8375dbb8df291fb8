"""Spec §7 metric sanity (H15)."""

import numpy as np
import pytest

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
