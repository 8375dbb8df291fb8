"""Direct tests of the Kalman predictor: exact ramps, irregular and bursty stamps, gaps, blend, config.

Noise-free ramps that the model can represent exactly must be predicted exactly once the filter has
converged (the estimation error then decays geometrically to round-off), whatever the stamps' spacing.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.trajectory.streams import bounded_limits
from uttg_collect.methods import UnknownMethodError, make_follower
from uttg_collect.predict.kalman_predictor import KalmanPredictor, PredictorConfig

T = 1.0 / 30.0
A0 = np.array([0.1, -0.5, 1.0])
V0 = np.array([1.0, -2.0, 0.3])
ACC = np.array([3.0, -1.0, 0.5])


def ramp(t: float, acc: np.ndarray | None = None) -> np.ndarray:
    """Three joints on different ramps (so a mix-up between the block-diagonal filters shows)."""
    q = A0 + V0 * t
    return q if acc is None else q + 0.5 * acc * t * t


def feed(p: KalmanPredictor, stamps: np.ndarray, f: Callable[[float], np.ndarray]) -> None:
    for t in stamps:
        p.update(float(t), f(float(t)))


def bursty_stamps(n_pairs: int, spacing: float, burst: float = 0.0007) -> np.ndarray:
    """Pairs of stamps ``burst`` apart, one pair every ``spacing`` (what a batching transport produces)."""
    base = spacing * np.arange(n_pairs)
    return np.sort(np.concatenate([base, base + burst]))


# -- exact ramps -------------------------------------------------------------------------------------


@pytest.mark.parametrize("horizon", [0.0, T, 0.1])
def test_constant_velocity_ramp_is_predicted_exactly(horizon: float) -> None:
    p = KalmanPredictor(3, PredictorConfig(input_period=T, model="cv"))
    stamps = T * np.arange(60)
    feed(p, stamps, ramp)
    t = float(stamps[-1])
    np.testing.assert_allclose(p.predict(t + horizon), ramp(t + horizon), rtol=0, atol=1e-9)
    np.testing.assert_allclose(p.velocity(), V0, rtol=0, atol=1e-8)
    assert p.acceleration() is None


@pytest.mark.parametrize("horizon", [0.0, T, 0.1])
def test_constant_acceleration_ramp_is_predicted_exactly_by_the_ca_model(horizon: float) -> None:
    p = KalmanPredictor(3, PredictorConfig(input_period=T, model="ca"))
    stamps = T * np.arange(120)
    feed(p, stamps, lambda t: ramp(t, ACC))
    t = float(stamps[-1])
    np.testing.assert_allclose(p.predict(t + horizon), ramp(t + horizon, ACC), rtol=0, atol=1e-9)
    np.testing.assert_allclose(p.velocity(), V0 + ACC * t, rtol=0, atol=1e-8)
    np.testing.assert_allclose(p.acceleration(), ACC, rtol=0, atol=1e-6)


def test_cv_model_lags_a_constant_acceleration_ramp_by_a_bounded_steady_error() -> None:
    """The CV model cannot represent acceleration: a steady, bounded lag (not divergence, not zero)."""
    p = KalmanPredictor(3, PredictorConfig(input_period=T, model="cv"))
    stamps = T * np.arange(300)
    feed(p, stamps, lambda t: ramp(t, ACC))
    t = float(stamps[-1])
    err = np.abs(p.velocity() - (V0 + ACC * t))
    assert np.all(err > 1e-4) and np.all(err < 0.2 * np.abs(ACC) + 1e-3)


# -- irregular and bursty stamps -----------------------------------------------------------------------


#: a regular-ish step followed by 0-3 near-simultaneous samples (a burst)
irregular_step = st.tuples(st.floats(0.3 * T, 3.0 * T), st.lists(st.floats(1e-5, 1e-3), max_size=3))


@settings(max_examples=40, deadline=None, derandomize=True)
@given(steps=st.lists(irregular_step, min_size=60, max_size=80), model=st.sampled_from(["cv", "ca"]))
def test_irregular_stamps_keep_exact_ramps_exact(steps: list[tuple[float, list[float]]], model: str) -> None:
    """Random spacing from 10 us to 3 input periods leaves a noise-free ramp exact after convergence.

    (The clamp this replaces stretched every step below 0.2 periods, so any burst broke this.)
    """
    acc = ACC if model == "ca" else None
    p = KalmanPredictor(3, PredictorConfig(input_period=T, model=model))
    gaps = [g for step, burst in steps for g in (step, *burst)]
    stamps = np.concatenate([[0.0], np.cumsum(gaps)])
    feed(p, stamps, lambda t: ramp(t, acc))
    t = float(stamps[-1])
    np.testing.assert_allclose(p.predict(t + T), ramp(t + T, acc), rtol=0, atol=1e-7)
    np.testing.assert_allclose(p.velocity(), V0 + (0.0 if acc is None else acc * t), rtol=0, atol=1e-6)


@pytest.mark.parametrize("sigma", [0.002, 1e-4])
@pytest.mark.parametrize("spacing", [T, 2 * T])
def test_bursty_stamps_keep_the_velocity_of_a_ramp(sigma: float, spacing: float) -> None:
    """The bug: pairs 0.7 ms apart were stepped as 0.2 input periods; 1 rad/s read as 0.03 rad/s.

    After convergence the velocity after *every* update (the short step of a pair included) is 1.0 rad/s
    within 1 %.
    """
    p = KalmanPredictor(1, PredictorConfig(input_period=T, measurement_std=sigma))
    velocities = []
    for t in bursty_stamps(60, spacing):
        p.update(float(t), np.array([1.0 * t]))
        velocities.append(float(p.velocity()[0]))
    np.testing.assert_allclose(velocities[20:], 1.0, rtol=0.01)
    t_last = float(bursty_stamps(60, spacing)[-1])
    np.testing.assert_allclose(p.predict(t_last + T), [t_last + T], rtol=0, atol=1e-6)


def test_bursty_noisy_ramp_velocity_is_unbiased() -> None:
    """With 2 mrad noise the estimate scatters, but its mean stays within 3 % of the true 1.0 rad/s."""
    rng = np.random.default_rng(17)
    p = KalmanPredictor(1, PredictorConfig(input_period=T))
    velocities = []
    for t in bursty_stamps(600, T):
        p.update(float(t), np.array([t + rng.normal(0.0, 0.002)]))
        velocities.append(float(p.velocity()[0]))
    assert abs(np.mean(velocities[50:]) - 1.0) < 0.03


def test_simultaneous_samples_are_one_measurement_with_combined_noise() -> None:
    """dt = 0: two updates equal one update with their mean and noise sigma / sqrt(2) (state and covariance)."""
    sigma = 0.002
    two = KalmanPredictor(2, PredictorConfig(input_period=T, measurement_std=sigma, min_samples=1))
    one = KalmanPredictor(2, PredictorConfig(input_period=T, measurement_std=sigma / np.sqrt(2), min_samples=1))
    for k in range(5):
        t = k * T
        two.update(t, ramp(t)[:2])
        one.update(t, ramp(t)[:2])
    t = 5 * T
    z1, z2 = ramp(t)[:2] + 0.003, ramp(t)[:2] - 0.001
    two._filter.R = np.array([[sigma**2]])  # the joints' shared measurement noise
    # Bring `one` to the same prior as `two` (up to here both saw the same data with different R).
    one._state = two._state.copy()
    one._filter.P = two._filter.P.copy()
    two.update(t, z1)
    two.update(t, z2)
    one.update(t, 0.5 * (z1 + z2))
    np.testing.assert_allclose(two._state, one._state, rtol=0, atol=1e-12)
    np.testing.assert_allclose(two._filter.P, one._filter.P, rtol=1e-9, atol=1e-15)


# -- gaps, order, input checks ---------------------------------------------------------------------------


def test_gap_resets_the_filter_and_is_counted() -> None:
    cfg = PredictorConfig(input_period=T, gap_periods=5.0)
    p = KalmanPredictor(3, cfg)
    feed(p, T * np.arange(30), ramp)
    assert p.resets == 0 and p.ready
    t_resume = 29 * T + 5.0 * T + 1e-6  # just over the threshold
    hold = np.array([0.4, 0.4, 0.4])
    p.update(t_resume, hold)
    assert p.resets == 1
    assert not p.ready and p.predict(t_resume + T) is None  # min_samples again after a reset
    np.testing.assert_array_equal(p.velocity(), np.zeros(3))  # the old velocity is forgotten
    p.update(t_resume + T, hold)
    p.update(t_resume + 2 * T, hold)
    assert p.ready
    np.testing.assert_allclose(p.predict(t_resume + 3 * T), hold, rtol=0, atol=1e-12)
    # just under the threshold is no gap; an explicit reset() (new episode) is not counted
    p.update(t_resume + 2 * T + 4.99 * T, hold)
    assert p.resets == 1
    p.reset()
    assert p.resets == 1 and p.velocity() is None and p.last_stamp is None


def test_decreasing_stamp_and_bad_samples_are_rejected() -> None:
    p = KalmanPredictor(3, PredictorConfig(input_period=T))
    p.update(1.0, ramp(1.0))
    with pytest.raises(ValueError, match="must not decrease"):
        p.update(0.99, ramp(0.99))
    for bad_t, bad_q in [(1.1, np.array([0.0, np.nan, 0.0])), (float("inf"), ramp(1.1)), (1.1, np.zeros(2))]:
        with pytest.raises(ValueError, match="finite"):
            p.update(bad_t, bad_q)
    assert p.last_stamp == 1.0  # nothing was taken in


# -- blend ---------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("blend_periods", [0.5, 1.0, 2.5])
def test_blend_keeps_the_prediction_continuous_across_updates(blend_periods: float) -> None:
    """At the instant a sample comes in the prediction equals the one just before it, for any blend
    length (2.5 periods: the previous cross-fade is still running at the next sample); once the blend
    time has passed it is the new posterior's."""
    rng = np.random.default_rng(3)
    blended = KalmanPredictor(3, PredictorConfig(input_period=T, blend_periods=blend_periods))
    plain = KalmanPredictor(3, PredictorConfig(input_period=T))
    stamps = np.cumsum(rng.uniform(0.5 * T, 1.5 * T, 40))
    lead = 0.06
    max_jump_plain = 0.0
    for k, t in enumerate(stamps):
        q = np.sin(3.0 * t + np.arange(3)) + rng.normal(0.0, 0.002, 3)
        before = blended.predict(t + lead, now=t)
        plain_before = plain.predict(t + lead)
        blended.update(float(t), q)
        plain.update(float(t), q)
        if before is None or k < 4:
            continue
        np.testing.assert_allclose(blended.predict(t + lead, now=t), before, rtol=0, atol=1e-12)
        max_jump_plain = max(max_jump_plain, float(np.abs(plain.predict(t + lead) - plain_before).max()))
        done = t + blend_periods * T
        np.testing.assert_allclose(blended.predict(done + lead, now=done), plain.predict(done + lead), atol=1e-12)
        # halfway through it is a convex combination: between the two ends for every joint
        mid = t + 0.5 * blend_periods * T
        ends = np.stack([before + 0 * mid, plain.predict(t + lead)])
        value = blended.predict(t + lead, now=mid)
        assert np.all(value >= ends.min(axis=0) - 1e-12) and np.all(value <= ends.max(axis=0) + 1e-12)
    assert max_jump_plain > 1e-3  # without a blend the prediction does jump: the check above can fail


def test_blend_off_ignores_now() -> None:
    p = KalmanPredictor(3, PredictorConfig(input_period=T))
    feed(p, T * np.arange(10), ramp)
    np.testing.assert_array_equal(p.predict(0.5, now=9 * T), p.predict(0.5))


# -- config ---------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("model", "kalman"),
        ("input_period", 0.0),
        ("input_period", float("nan")),
        ("measurement_std", -1.0),
        ("measurement_std", float("inf")),
        ("process_noise", 0.0),
        ("initial_velocity_std", 0.0),
        ("initial_acceleration_std", -2.0),
        ("gap_periods", 0.0),
        ("blend_periods", -0.5),
        ("blend_periods", float("nan")),
        ("min_samples", 0),
        ("min_samples", 2.5),
    ],
)
def test_config_rejects_bad_values(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        PredictorConfig(**{field: value})


@pytest.mark.parametrize("params", ["q=0", "sigma_mrad=-1", "model=kalman", "blend=-1", "q=nan"])
def test_method_spec_with_bad_predictor_parameters_is_one_error(params: str) -> None:
    with pytest.raises(UnknownMethodError, match="predictor"):
        make_follower(f"uttg-rapid+kf:{params}", bounded_limits(), 30.0, 200.0)
