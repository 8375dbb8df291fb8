"""Online generator behaviour: continuity across re-plans (H8), ramps and lag (H10, H16), bad input."""

import numpy as np
import pytest

from tests.trajectory.streams import assert_feasible_and_c2, bounded_limits, drive
from uttg_collect import metrics
from uttg_collect.method_spec import MethodSpec, ms
from uttg_collect.methods import PRESETS, UnknownMethodError, make_follower, parse_method
from uttg_collect.trajectory.follower import InvalidTargetError, PushStatus
from uttg_collect.trajectory.limits import JointLimits

UTTG = ["uttg-precise", "uttg-rapid", "uttg-precise+kf", "uttg-rapid+kf", "uttg-smooth", "uttg-fast"]


def smooth_stream(rate_in=30.0, t_end=3.0, joints=3, seed=0):
    rng = np.random.default_rng(seed)
    freqs, phases = rng.uniform(0.2, 0.8, joints), rng.uniform(0, 6, joints)
    t = np.arange(0, t_end, 1 / rate_in)
    q = 0.25 * np.sin(2 * np.pi * freqs * t[:, None] + phases) + rng.normal(scale=0.001, size=(len(t), joints))
    return [(float(ti), qi) for ti, qi in zip(t, q)]


@pytest.mark.parametrize("method", UTTG)
def test_h8_continuous_and_within_limits_across_replans(method):
    lim = bounded_limits()
    follower = make_follower(method, lim, 30.0, 200.0)
    events = smooth_stream()
    follower.reset(0.0, events[0][1])
    _, states = drive(follower, events, 3.5)
    assert_feasible_and_c2(states, 1e-3, lim)
    assert follower.stats.plans > 40


@pytest.mark.parametrize("method", UTTG)
def test_output_follows_the_operator(method):
    follower = make_follower(method, JointLimits.unlimited(3), 30.0, 200.0)
    events = smooth_stream(seed=3)
    follower.reset(0.0, events[0][1])
    times, states = drive(follower, events, 3.0)
    stamps = np.array([t for t, _ in events])
    truth = np.array([q for _, q in events])
    inside = (stamps > 0.5) & (stamps < 2.5)
    result = metrics.latency(times, states[:, 0], stamps[inside], truth[inside], max_lag=0.3)
    assert result.latency < 0.15
    # rad, after lag compensation, on a 0.25 rad motion with 1 mrad noise; a constant-velocity predictor
    # overshoots at every reversal of a sinusoid, so predicted variants get a looser bound.
    assert result.error < (0.012 if "kf" in parse_method(method).base else 0.005)


def ramp(rate_in=30.0, t_end=4.0, v=0.5):
    t = np.arange(0, t_end, 1 / rate_in)
    return [(float(ti), np.array([v * ti])) for ti in t]


def measured_lag(follower, rate_in=30.0, t_end=4.0, v=0.5):
    follower.reset(0.0, np.zeros(1))
    times, states = drive(follower, ramp(rate_in, t_end, v), t_end, rate=200.0)
    window = (times > 1.5) & (times < t_end - 0.5)
    return (v * times[window] - states[window, 0, 0]) / v


@pytest.mark.parametrize("lookahead", [1, 4, 8])
def test_h16_precise_lag_is_queue_depth_times_input_period(lookahead):
    follower = make_follower(f"uttg-precise:lookahead={lookahead}", JointLimits.unlimited(1), 30.0, 200.0)
    lag = measured_lag(follower)
    assert lag.mean() == pytest.approx(lookahead / 30.0, abs=0.4 / 30.0)


def test_h16_rapid_lag_and_predictor_lead_on_a_ramp():
    plain = measured_lag(make_follower("uttg-rapid", JointLimits.unlimited(1), 30.0, 200.0))
    assert plain.mean() <= 2.5 / 30.0
    predicted = measured_lag(make_follower("uttg-rapid+kf", JointLimits.unlimited(1), 30.0, 200.0))
    # A noiseless ramp is exactly what a constant-velocity predictor extrapolates: the lag vanishes.
    assert abs(predicted.mean()) < 0.1 / 30.0
    assert predicted.max() - predicted.min() < 0.5 / 30.0


@pytest.mark.parametrize("method", ["zoh", "linear", "ruckig"] + UTTG)
def test_bad_samples_are_rejected_or_dropped_and_counted(method):
    lim = bounded_limits()
    follower = make_follower(method, lim, 30.0, 200.0)
    follower.reset(0.0, np.zeros(3))
    assert follower.push(0.0, np.zeros(3)) is PushStatus.ACCEPTED
    with pytest.raises(InvalidTargetError, match="non-finite"):
        follower.push(0.03, np.array([0.0, np.nan, 0.0]))
    with pytest.raises(InvalidTargetError, match="shape"):
        follower.push(0.03, np.zeros(4))
    assert follower.push(0.0, np.zeros(3)) is PushStatus.DROPPED_DUPLICATE
    assert follower.push(0.033, np.full(3, 9.0)) is PushStatus.CLIPPED
    assert follower.push(0.01, np.zeros(3)) is PushStatus.DROPPED_OUT_OF_ORDER
    assert follower.push(1e6, np.zeros(3)) is PushStatus.DROPPED_FUTURE
    s = follower.stats
    assert (s.accepted, s.clipped, s.dropped_duplicate, s.dropped_out_of_order, s.dropped_future) == (2, 1, 1, 1, 1)
    q, _, _ = follower.state(0.05)  # still usable
    assert np.all(np.isfinite(q))


@pytest.mark.parametrize("method", UTTG + ["ruckig"])
def test_stall_comes_to_rest_and_huge_jump_is_reached_within_limits(method):
    lim = bounded_limits()
    follower = make_follower(method, lim, 30.0, 200.0)
    events = smooth_stream(t_end=1.0)
    events.append((1.05, np.full(3, 1.4)))  # a huge jump, then silence
    follower.reset(0.0, events[0][1])
    times, states = drive(follower, events, 6.0)
    assert_feasible_and_c2(states, 1e-3, lim)
    end = times > 5.5
    assert np.allclose(states[end, 1], 0.0, atol=1e-9)  # at rest: never extrapolates forever
    assert np.allclose(states[-1, 0], 1.4, atol=0.05)
    steps = np.abs(np.diff(states[:, 0], axis=0))
    assert steps.max() <= lim.velocity.max() * 1e-3 * (1 + 1e-6)


def test_method_names_and_parameters():
    assert parse_method("uttg-rapid+kf:mu=0.3:horizon_ms=30") == MethodSpec(
        "uttg-rapid+kf", generator={"mu": 0.3, "prediction_horizon": ms(30)}
    )
    fast = parse_method("uttg-fast:mu=0.4")
    assert fast.base == "uttg-rapid+kf" and fast.generator["mu"] == 0.4
    assert fast.generator["grid_latency"] == PRESETS["uttg-fast"].generator["grid_latency"]
    with pytest.raises(UnknownMethodError, match="choose from"):
        parse_method("spline")
    with pytest.raises(UnknownMethodError, match="key=value"):
        parse_method("uttg-rapid:mu")
    with pytest.raises(UnknownMethodError, match="takes no parameter"):
        make_follower("linear:mu=0.3", JointLimits.unlimited(1), 30, 200)
    with pytest.raises(UnknownMethodError, match="not a number"):
        make_follower("uttg-rapid:mu=abc", JointLimits.unlimited(1), 30, 200)


def test_reach_fraction_keeps_a_too_fast_operator_pursued_at_the_limit():
    """An operator faster than the velocity limit: with reachable knots the output runs near the limit
    (the whole plan is not stretched), and the output stays feasible and C2."""
    lim = bounded_limits()
    v = 3.0 * float(lim.velocity.max())
    t = np.arange(0.0, 1.0, 1 / 30.0)
    events = [(float(ti), np.full(3, min(v * ti, 1.2))) for ti in t]
    speeds = {}
    for reach in (None, 0.9):
        spec = "uttg-rapid:tick=0:jump=1000" + ("" if reach is None else f":reach={reach}")
        follower = make_follower(spec, lim, 30.0, 200.0)
        follower.reset(0.0, events[0][1])
        times, states = drive(follower, events, 2.5)
        assert_feasible_and_c2(states, 1e-3, lim)
        speeds[reach] = np.abs(states[:, 1]).max() / lim.velocity.max()
    assert speeds[0.9] >= speeds[None] - 1e-9
    assert speeds[0.9] > 0.8
    assert np.allclose(states[-1, 0], 1.2, atol=0.05)  # the pulled-back chase still arrives
    with pytest.raises(UnknownMethodError, match="reach_fraction"):
        make_follower("uttg-rapid:reach=1.5", lim, 30, 200)


def _lag_under_delay(method: str, delay: float, v: float = 0.5, rate_in: float = 25.0, t_end: float = 4.0) -> float:
    """Mean lag [s] behind a ramp whose samples arrive ``delay`` after their stamps."""
    follower = make_follower(method, JointLimits.unlimited(1), rate_in, 200.0)
    follower.reset(0.0, np.zeros(1))
    events = ramp(rate_in, t_end, v)
    times = np.arange(0.0, t_end, 1.0 / 200.0)
    out, k = np.empty(len(times)), 0
    for n, t in enumerate(times):
        while k < len(events) and events[k][0] + delay <= t + 1e-12:
            follower.push(*events[k])
            k += 1
        out[n] = follower.state(t)[0][0]
    window = (times > 2.0) & (times < t_end - 0.3)
    return float(np.mean(v * times[window] - out[window]) / v)


def test_grid_predictor_compensates_a_constant_transport_delay():
    """Grid knots are anchored at the arrival: on a ramp a CV predictor removes the whole delay, and the plain
    variant lags by exactly the delay more (the plan's horizon, hence its shape, does not depend on it)."""
    plain, predicted = "uttg-rapid:grid_periods=1.5:points=1:tick=0", "uttg-smooth"
    for method, extra in ((plain, 0.08), (predicted, 0.0)):
        assert _lag_under_delay(method, 0.08) - _lag_under_delay(method, 0.0) == pytest.approx(extra, abs=3e-3)


@pytest.mark.parametrize("method", ["uttg-rapid", "uttg-rapid+kf", "uttg-fast"])
def test_a_jump_move_is_re_aimed_by_the_next_target(method):
    """A jump starts a synchronized quintic to the target; when the operator is already elsewhere one input
    later (an IK flip undone), the move turns toward the new target from its exact state instead of running
    to the stale one first."""
    lim = bounded_limits()
    follower = make_follower(method, lim, 30.0, 200.0)
    start = np.zeros(3)
    events = [(k / 30.0, start) for k in range(30)]
    events.append((1.0, np.array([1.2, 0.0, 0.0])))  # a jump that takes the quintic ~1 s ...
    events += [(1.0 + k / 30.0, start) for k in range(1, 60)]  # ... undone one input period later
    follower.reset(0.0, start)
    times, states = drive(follower, events, 3.0)
    assert_feasible_and_c2(states, 1e-3, lim)
    # Without the re-aim the output reaches 1.2 rad and is still away at 3 s; with it, it turns once the undo
    # arrives (33 ms into the move). A constant-velocity predictor extrapolates the outlier for a while (up to
    # 0.28 rad either way), the plain spline hardly moves (1.2 mrad).
    excursion = np.abs(states[:, 0, 0]).max()
    assert excursion < (0.3 if "kf" in method or "fast" in method else 0.01)
    settled = times > 2.2
    assert np.allclose(states[settled, 0], 0.0, atol=1e-3)


def test_the_allowed_range_does_not_widen_an_out_of_range_start_further():
    """A plan may end within the round-off tolerance beyond a limit; a re-plan from there may stay that far out
    but not add another tolerance on top, or a joint re-planned every tick at its limit creeps out of range."""
    lim = bounded_limits()
    lower, upper = lim.allowed_range(np.array([1.5 + 1e-9, 1.5 + 1e-3, 0.0]))
    assert upper.tolist() == [1.5 + 1e-9, 1.5 + 1e-3, 1.5 + 1e-9]
    assert lower.tolist() == [-1.5 - 1e-9] * 3
