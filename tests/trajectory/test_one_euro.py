"""The One Euro filter's math, the reference implementation's ground truth, and the ``oneeuro`` method."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.trajectory.streams import bounded_limits, drive
from uttg_collect.methods import UnknownMethodError, make_follower
from uttg_collect.trajectory.baselines import LinearInterpolation
from uttg_collect.trajectory.one_euro import OneEuroFilter, OneEuroInterpolation, smoothing_factor

# The first 24 rows of groundTruth.csv in casiez/OneEuroFilter (timestamp, noisy, filtered), made by the reference
# implementations with freq 120 Hz, mincutoff 1.0, beta 0.1, dcutoff 1.0; printed to 6 significant digits.
GROUND_TRUTH = np.array(
    [
        [0.0, -0.0385099, -0.0385099],
        [0.00833333, -0.0280664, -0.0379872],
        [0.0166667, 0.048622, -0.0334427],
        [0.025, 0.111498, -0.0252696],
        [0.0333333, 0.053026, -0.0207099],
        [0.0416667, 0.120548, -0.0119912],
        [0.05, 0.00972308, -0.0106507],
        [0.0583333, 0.074193, -0.00526521],
        [0.0666667, -0.0236801, -0.00641239],
        [0.075, 0.0462396, -0.00308863],
        [0.0833333, 0.0892027, 0.00291027],
        [0.0916667, 0.158329, 0.0135545],
        [0.1, 0.0423086, 0.01552],
        [0.108333, 0.0887203, 0.0206024],
        [0.116667, 0.039102, 0.0218784],
        [0.125, 0.140277, 0.030313],
        [0.133333, 0.156938, 0.0396331],
        [0.141667, 0.0961089, 0.0438101],
        [0.15, 0.216881, 0.0572083],
        [0.158333, 0.067538, 0.057997],
        [0.166667, 0.0737634, 0.0591871],
        [0.175, 0.0989231, 0.0621793],
        [0.183333, 0.148209, 0.0687489],
        [0.191667, 0.0959887, 0.0708137],
    ]
)


def run(f: OneEuroFilter, stamps, values) -> np.ndarray:
    return np.array([f(t, np.atleast_1d(x)) for t, x in zip(stamps, values)])


def test_defaults_are_the_reference_implementations():
    f = OneEuroFilter()
    assert (f.min_cutoff, f.beta, f.d_cutoff) == (1.0, 0.0, 1.0)


def test_smoothing_factor_is_the_first_order_low_pass_discretisation():
    dt, fc = 0.01, 3.0
    tau = 1 / (2 * math.pi * fc)
    assert smoothing_factor(fc, dt) == pytest.approx(dt / (dt + tau), rel=1e-15)


def test_reference_ground_truth_rows():
    f = OneEuroFilter(min_cutoff=1.0, beta=0.1, d_cutoff=1.0)
    out = run(f, GROUND_TRUTH[:, 0], GROUND_TRUTH[:, 1])[:, 0]
    np.testing.assert_allclose(out, GROUND_TRUTH[:, 2], atol=2e-6)  # the table's print precision
    # beta matters on these rows: a plain low-pass misses them by far more than the tolerance
    plain = run(OneEuroFilter(1.0, 0.0, 1.0), GROUND_TRUTH[:, 0], GROUND_TRUTH[:, 1])[:, 0]
    assert np.abs(plain - GROUND_TRUTH[:, 2]).max() > 1e-3


def test_constant_input_is_unchanged_on_irregular_stamps():
    stamps = np.cumsum([0.0, 0.004, 0.04, 0.013, 0.1, 0.0007, 0.033])
    x = np.array([0.3, -1.2, 0.0])
    out = run(OneEuroFilter(0.5, 20.0, 2.0), stamps, [x] * len(stamps))
    assert np.array_equal(out, np.tile(x, (len(stamps), 1)))


def test_step_with_beta_zero_is_the_closed_form_low_pass():
    dt, fc = 0.02, 2.0
    a = dt / (dt + 1 / (2 * math.pi * fc))
    n = np.arange(1, 40)
    out = run(OneEuroFilter(min_cutoff=fc, beta=0.0), np.arange(40) * dt, np.r_[0.0, np.ones(39)])[:, 0]
    assert out[0] == 0.0
    np.testing.assert_allclose(out[1:], 1 - (1 - a) ** n, rtol=1e-12, atol=1e-15)


def test_step_with_beta_raises_the_cutoff_by_the_filtered_speed():
    dt, fc, beta, dc, h = 0.01, 1.0, 5.0, 1.5, 0.2
    out = run(OneEuroFilter(fc, beta, dc), [0.0, dt], [0.0, h])[:, 0]
    speed = smoothing_factor(dc, dt) * h / dt  # the derivative filter starts at zero
    a = smoothing_factor(fc + beta * speed, dt)
    assert out[1] == pytest.approx(a * h, rel=1e-12)
    assert out[1] > smoothing_factor(fc, dt) * h  # it follows a fast move more closely than the plain low-pass


def test_irregular_stamps_use_each_gap():
    stamps, values = [0.0, 0.01, 0.06], [0.0, 1.0, 1.0]
    fc, beta, dc = 1.0, 2.0, 1.0
    out = run(OneEuroFilter(fc, beta, dc), stamps, values)[:, 0]
    d1 = smoothing_factor(dc, 0.01) * (1.0 / 0.01)
    y1 = smoothing_factor(fc + beta * d1, 0.01) * 1.0
    d2 = d1 + smoothing_factor(dc, 0.05) * ((1.0 - y1) / 0.05 - d1)
    y2 = y1 + smoothing_factor(fc + beta * abs(d2), 0.05) * (1.0 - y1)
    np.testing.assert_allclose(out, [0.0, y1, y2], rtol=1e-12)
    uniform = run(OneEuroFilter(fc, beta, dc), [0.0, 0.01, 0.02], values)[:, 0]
    assert abs(uniform[2] - y2) > 1e-3


def test_joints_are_filtered_independently():
    stamps = np.arange(10) * 0.02
    x = np.column_stack([np.sin(stamps * 7), np.zeros(10), stamps**2])
    together = run(OneEuroFilter(1.0, 3.0), stamps, x)
    for j in range(3):
        np.testing.assert_array_equal(together[:, j], run(OneEuroFilter(1.0, 3.0), stamps, x[:, j])[:, 0])


def test_reset_forgets_history_and_stamps_must_increase():
    f = OneEuroFilter()
    f(0.0, np.array([1.0]))
    with pytest.raises(ValueError, match="increase"):
        f(0.0, np.array([2.0]))
    f.reset()
    assert f(0.0, np.array([5.0]))[0] == 5.0


@pytest.mark.parametrize(
    "kwargs",
    [
        {"min_cutoff": 0.0},
        {"min_cutoff": -1.0},
        {"min_cutoff": math.nan},
        {"d_cutoff": 0.0},
        {"d_cutoff": math.inf},
        {"beta": -0.1},
        {"beta": math.inf},
    ],
)
def test_bad_filter_parameters_raise(kwargs):
    with pytest.raises(ValueError):
        OneEuroFilter(**kwargs)


@pytest.mark.parametrize(
    "spec",
    [
        "oneeuro:min_cutoff=0",
        "oneeuro:beta=-1",
        "oneeuro:d_cutoff=nan",
        "oneeuro:min_cutoff=inf",
        "oneeuro:beta=fast",
        "oneeuro:mu=0.5",
        "oneeuro:beta",
    ],
)
def test_bad_spec_parameters_are_unknown_method_errors(spec):
    with pytest.raises(UnknownMethodError):
        make_follower(spec, bounded_limits(), 25.0, 200.0)


def test_spec_parameters_reach_the_filter():
    f = make_follower("oneeuro:min_cutoff=0.5:beta=16:d_cutoff=2", bounded_limits(), 25.0, 200.0)
    assert isinstance(f, OneEuroInterpolation)
    assert (f.filter.min_cutoff, f.filter.beta, f.filter.d_cutoff) == (0.5, 16.0, 2.0)
    assert f.input_period == pytest.approx(0.04)
    g = make_follower("oneeuro", bounded_limits(), 25.0, 200.0)
    assert (g.filter.min_cutoff, g.filter.beta, g.filter.d_cutoff) == (1.0, 0.0, 1.0)


def test_oneeuro_is_linear_on_the_filtered_samples():
    """Through drive(): the follower equals ``linear`` fed with the same samples filtered beforehand."""
    limits = bounded_limits(2)
    rng = np.random.default_rng(3)
    stamps = np.cumsum(rng.uniform(0.03, 0.05, 40))
    targets = np.column_stack([0.8 * np.sin(2 * stamps), 0.3 * np.cos(5 * stamps)]) + rng.normal(0, 0.01, (40, 2))
    events = [(float(t), q) for t, q in zip(stamps, targets)]
    t_end = float(stamps[-1]) + 0.3

    follower = make_follower("oneeuro:min_cutoff=1:beta=16", limits, 25.0, 200.0)
    follower.reset(0.0, np.zeros(2))
    _, states = drive(follower, events, t_end)

    f = OneEuroFilter(1.0, 16.0, 1.0)
    filtered = [(t, f(t, q)) for t, q in events]
    linear = LinearInterpolation(limits, 1 / 25.0)
    linear.reset(0.0, np.zeros(2))
    _, expected = drive(linear, filtered, t_end)

    assert np.all(np.isfinite(states))
    np.testing.assert_allclose(states, expected, rtol=0, atol=1e-15)
    assert follower.stats.accepted == len(events)
    # filtered, so not equal to plain linear on the noisy samples, and it ends at the filter's last value
    plain = LinearInterpolation(limits, 1 / 25.0)
    plain.reset(0.0, np.zeros(2))
    _, raw = drive(plain, events, t_end)
    assert np.abs(raw[:, 0] - states[:, 0]).max() > 1e-3
    np.testing.assert_allclose(states[-1, 0], filtered[-1][1], atol=1e-15)


def test_clipped_targets_are_filtered_within_limits():
    limits = bounded_limits(1)
    follower = make_follower("oneeuro:min_cutoff=2:beta=1", limits, 25.0, 200.0)
    follower.reset(0.0, np.zeros(1))
    events = [(0.04 * k, np.array([3.0 if k % 2 else -3.0])) for k in range(20)]
    _, states = drive(follower, events, 1.0)
    assert follower.stats.clipped == 20
    assert np.all(np.abs(states[:, 0]) <= 1.5)
