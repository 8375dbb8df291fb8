"""The output guard: it passes every command that keeps the limits unchanged, and whatever it is fed
(jumps, noise, NaN, a held command), what it sends keeps the position, velocity, acceleration and jerk
limits as finite differences at the servo rate — the way ``metrics.limit_violations`` counts them."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.trajectory.streams import bounded_limits, drive
from uttg_collect import metrics
from uttg_collect.methods import make_follower
from uttg_collect.trajectory.output_guard import OutputGuard

DT = 0.005


def test_a_plan_within_the_limits_passes_unchanged() -> None:
    limits = bounded_limits(3)
    follower = make_follower("uttg-smooth", limits, 25.0, 200.0)
    follower.reset(0.0, np.zeros(3))
    rng = np.random.default_rng(3)
    events = [
        (k / 25.0, np.clip(0.8 * np.sin(k / 8.0 + np.arange(3)) + rng.normal(0, 0.01, 3), -1.4, 1.4)) for k in range(75)
    ]
    _, states = drive(follower, events, 3.0, rate=200.0)
    guard = OutputGuard(limits, DT)
    guard.reset(np.zeros(3))
    sent = np.array([guard.command(*s) for s in states])
    assert guard.acted == 0
    np.testing.assert_array_equal(sent, states[:, 0])


def test_a_jump_reaches_the_target_within_the_limits_and_stops_there() -> None:
    limits = bounded_limits(3)
    guard = OutputGuard(limits, DT)
    guard.reset(np.zeros(3))
    target = np.array([1.2, -1.0, 0.4])
    sent = np.array([guard.command(target) for _ in range(400)])
    assert metrics.limit_violations(sent, DT, limits) == 0
    np.testing.assert_allclose(sent[-1], target, atol=1e-9)
    assert guard.acted < 400  # it stopped acting once the robot got there
    # time-optimal: 1.2 rad at 2 rad/s, 15 rad/s^2 and 600 rad/s^3 takes ~0.75 s
    arrived = np.flatnonzero(np.abs(sent[:, 0] - 1.2) < 1e-6)[0] * DT
    assert 0.7 < arrived < 0.85


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 100_000), kind=st.sampled_from(["jumps", "noise", "nan", "hold-then-plan"]))
def test_whatever_it_is_fed_what_it_sends_keeps_the_limits(seed: int, kind: str) -> None:
    rng = np.random.default_rng(seed)
    limits = bounded_limits(3)
    guard = OutputGuard(limits, DT)
    q0 = rng.uniform(-1.0, 1.0, 3)
    guard.reset(q0)
    sent = []
    desired = q0.copy()
    for k in range(600):
        if kind == "jumps" and k % int(rng.integers(5, 120)) == 0:
            desired = rng.uniform(-2.0, 2.0, 3)  # also beyond the position limits
        elif kind == "noise":
            desired = q0 + 0.05 * rng.standard_normal(3)
        elif kind == "nan":
            desired = np.where(rng.random(3) < 0.2, np.nan, rng.uniform(-1.4, 1.4, 3))
        elif kind == "hold-then-plan":
            # a plan moving at speed, held for a stall, then resumed where the plan is by now
            t = k * DT
            desired = np.clip(0.9 * np.sin(2.0 * t + np.arange(3)), -1.4, 1.4)
            if 200 <= k < 240:
                desired = sent[199]
        sent.append(guard.command(desired))
    y = np.array(sent)
    assert np.all(np.isfinite(y))
    assert metrics.limit_violations(y, DT, limits) == 0
