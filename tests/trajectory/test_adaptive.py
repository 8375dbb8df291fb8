"""Speed-adaptive smoothing (trajectory/adaptive.py and the generator's adaptive_* / lead_speed fields)."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.trajectory.streams import assert_feasible_and_c2, bounded_limits, drive
from uttg_collect.methods import make_follower
from uttg_collect.trajectory.adaptive import lead_factor
from uttg_collect.trajectory.generator import GeneratorConfig
from uttg_collect.trajectory.one_euro import OneEuroFilter, smoothing_factor

ADAPTIVE = (
    "uttg-rapid+kf:grid_periods=1:tick=0:reach=0.9:points=3:weight=0.05:horizon_periods=1:q=5:min_cutoff=1:beta=64"
)
PLAIN = ADAPTIVE.split(":min_cutoff")[0]


def test_smoothing_falls_with_speed_monotonically():
    """One Euro's gain (trust in the new sample) rises with speed; the prior's share, the smoothing, falls."""
    speeds = np.linspace(0.0, 5.0, 200)
    gain = smoothing_factor(1.0 + 64.0 * speeds, 0.04)
    assert np.all(np.diff(gain) > 0) and np.all((gain > 0) & (gain < 1))
    assert gain[-1] > 0.98
    lead = lead_factor(speeds, 0.2)
    assert lead[0] == 0.0 and np.all(np.diff(lead) > 0) and lead[-1] < 1.0
    assert lead_factor(np.array([-0.2, 0.2]), 0.2) == pytest.approx([0.5, 0.5])


def test_speed_estimate_follows_a_ramp_per_joint_and_decays_at_rest():
    """One Euro differentiates against its own (lagging) estimate: on a ramp the speed has the ramp's sign
    and at least its size (the lag counts as speed, so the filter catches up); at rest it decays to 0."""
    f = OneEuroFilter(1.0, 64.0, d_cutoff=2.0)
    assert f.speed == 0.0
    for k in range(300):
        t = 0.04 * k
        f(t, np.array([0.3 * t, -0.1 * t, 0.0]))
    speed = f.speed
    assert speed[0] >= 0.3 and speed[1] <= -0.1 and speed[2] == 0.0
    assert speed[0] < 0.5 and speed[1] > -0.2
    for k in range(300, 400):
        f(0.04 * k, np.array([0.3 * 12.0, -0.1 * 12.0, 0.0]))
    assert np.all(np.abs(f.speed) < 1e-3)


def test_default_config_keeps_adaptive_smoothing_off():
    cfg = GeneratorConfig()
    assert cfg.adaptive_min_cutoff is None and cfg.lead_speed is None
    with pytest.raises(ValueError):
        GeneratorConfig(adaptive_min_cutoff=-1.0)
    with pytest.raises(ValueError):
        GeneratorConfig(adaptive_min_cutoff=1.0, adaptive_beta=-1.0)
    with pytest.raises(ValueError):
        GeneratorConfig(lead_speed=0.0)


def _output_mav(method: str, events, t_end: float) -> float:
    lim = bounded_limits()
    follower = make_follower(method, lim, 25.0, 200.0)
    follower.reset(0.0, np.zeros(3))
    _, states = drive(follower, events, t_end, rate=200.0)
    q = states[100:, 0]  # after the start-up move
    return float(np.mean(np.abs(np.diff(q, n=2, axis=0)))) / 0.005**2


def test_stationary_noisy_input_is_smoothed_more_than_without_adaptation():
    """Encoder-tick flicker on a resting arm: the adaptive generator moves much less."""
    rng = np.random.default_rng(3)
    tick = 0.0015339
    events = [(0.04 * k, tick * rng.integers(-1, 2, 3).astype(float)) for k in range(100)]
    plain, adaptive = _output_mav(PLAIN, events, 4.0), _output_mav(ADAPTIVE, events, 4.0)
    assert adaptive < 0.5 * plain


def test_fast_motion_is_not_lagged_much_more_than_without_adaptation():
    """At speed the cutoff is high: a 1 rad/s ramp is followed within a few ms of the plain generator."""
    events = [(0.04 * k, np.full(3, min(1.0 * 0.04 * k, 1.2))) for k in range(40)]
    lim = bounded_limits()
    outs = []
    for method in (PLAIN, ADAPTIVE):
        follower = make_follower(method, lim, 25.0, 200.0)
        follower.reset(0.0, np.zeros(3))
        times, states = drive(follower, events, 1.0, rate=200.0)
        outs.append(states[:, 0, 0])
    window = (times > 0.5) & (times < 0.9)
    lag_ms = 1000 * np.mean(outs[0][window] - outs[1][window]) / 1.0
    assert lag_ms < 10.0


event = st.tuples(st.floats(0.005, 0.08), st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))


@settings(max_examples=25, deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(spec=st.lists(event, min_size=3, max_size=30), scale=st.sampled_from([0.002, 0.05, 0.3]))
def test_c2_and_limits_across_replans_on_random_inputs(spec, scale):
    lim = bounded_limits()
    follower = make_follower(ADAPTIVE + ":lead_speed=0.2", lim, 25.0, 200.0)
    follower.reset(0.0, np.zeros(3))
    t, last, events = 0.0, np.zeros(3), []
    for gap, values in spec:
        t += gap
        last = np.clip(last + scale * np.array(values), -1.4, 1.4)
        events.append((t, last))
    _, states = drive(follower, events, t + 0.3)
    assert_feasible_and_c2(states, 1e-3, lim)
