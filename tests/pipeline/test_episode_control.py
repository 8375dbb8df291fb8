"""Episode ending rules, the watchdog, rest detection and the mapping of foreign clocks."""

from __future__ import annotations

import numpy as np
import pytest

from uttg_collect.pipeline.clocks import ClockMapper, WallClock
from uttg_collect.pipeline.episode_end import EpisodeController, EpisodeEvents
from uttg_collect.pipeline.watchdog import InputWatchdog, RestDetector

DT = 0.005


def _step(controller, t, q, finished=False, failure=None, sim=None):
    return controller.step(t, np.asarray(q, float), finished, failure, sim)


def test_time_limit_and_keys() -> None:
    events = EpisodeEvents()
    c = EpisodeController(1.0, DT, events)
    assert _step(c, 0.5, [0.0]) is None
    assert _step(c, 1.0, [0.0]).reason == "time limit"
    events.request("rerecord")
    out = _step(EpisodeController(5.0, DT, events), 0.1, [0.0])
    assert out.discard and not out.stop_session
    events.clear()
    events.request("stop")
    out = _step(EpisodeController(5.0, DT, events), 0.1, [0.0])
    assert out.stop_session and not out.discard
    events.request("interrupt")
    assert _step(EpisodeController(5.0, DT, events), 0.1, [0.0]).reason == "interrupted"
    with pytest.raises(ValueError):
        events.request("dance")


def test_finished_source_ends_after_rest_and_tail() -> None:
    c = EpisodeController(10.0, DT, tail_s=0.1)
    assert _step(c, 0.1, [0.0], finished=True) is None and not c.feeding
    t, q = 0.1, 0.0
    outcome = None
    while outcome is None:  # still moving for 0.3 s, then at rest
        t += DT
        q = q + 0.01 if t < 0.4 else q
        outcome = _step(c, t, [q], finished=True)
    assert outcome.reason == "source finished" and 0.5 < t < 0.6


def test_failure_that_never_rests_times_out() -> None:
    c = EpisodeController(10.0, DT, brake_timeout_s=0.2)
    t, outcome = 0.0, None
    while outcome is None:
        t += DT
        outcome = _step(c, t, [t], failure="unplugged")
    assert "source failed: unplugged" in outcome.reason and "not at rest" in outcome.reason


def test_sim_end_wins() -> None:
    assert "unstable" in _step(EpisodeController(10.0, DT), 0.1, [0.0], sim="unstable").reason


def test_watchdog_counts_each_stall_once() -> None:
    w = InputWatchdog(0.5)
    assert not w.stalled(10.0)  # no input yet: nothing to miss
    w.feed(1.0)
    assert not w.stalled(1.4) and w.stalled(1.6) and w.stalled(2.0)
    w.feed(2.1)
    assert not w.stalled(2.2) and w.stalled(3.0)
    assert w.stalls == 2
    with pytest.raises(ValueError):
        InputWatchdog(0.0)


def test_rest_detector() -> None:
    r = RestDetector(DT, hold_s=0.02)
    assert not any(r.update(np.array([k * 0.1])) for k in range(5))
    assert [r.update(np.array([0.4])) for _ in range(5)][-1]


def test_clock_mapper_takes_the_least_delayed_sample() -> None:
    m = ClockMapper(drift=0.0)
    # sender clock 100 s ahead; delays 20, 5, 30 ms
    assert m.map(100.0, 0.02) == pytest.approx(0.02)
    assert m.map(100.04, 0.045) == pytest.approx(0.045)
    assert m.map(100.08, 0.11) == pytest.approx(0.085)  # offset from the 5 ms sample: jitter removed
    assert m.map(100.12, 0.13) <= 0.13
    # a burst read in one poll: equal arrival stamps still map to strictly increasing times
    tied = [m.map(100.2 + 0.0005 * i, 0.3) for i in range(4)]
    assert np.all(np.diff(tied) > 0) and tied[0] <= 0.3 and tied[-1] <= 0.3 + 4 * ClockMapper.MIN_STEP_S


def test_wall_clock_sleeps_precisely() -> None:
    clock = WallClock()
    clock.start()
    lateness = [clock.sleep_until(0.002 * k) for k in range(1, 30)]
    assert max(lateness) < 0.02 and float(np.median(lateness)) < 0.001
