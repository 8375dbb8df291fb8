"""Property test: random hostile input streams never make the output leave the limits or lose C2.

Streams mix plausible motion with NaN/inf targets, wrong lengths, duplicate, out-of-order and far-future
stamps, huge jumps, targets beyond the position limits and stalls. The output is sampled at 1 kHz.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.trajectory.streams import assert_feasible_and_c2, bounded_limits
from uttg_collect.methods import make_follower
from uttg_collect.trajectory.follower import InvalidTargetError

METHODS = [
    "uttg-precise",
    "uttg-rapid",
    "uttg-precise+kf",
    "uttg-rapid+kf",
    "uttg-smooth",
    "uttg-fast",
    # speed-adaptive smoothing and lead (GeneratorConfig.adaptive_* / lead_speed), beyond the presets
    "uttg-rapid+kf:grid_periods=1:tick=0:reach=0.9:points=3:weight=0.05:min_cutoff=1:beta=256:lead_speed=0.1",
    "uttg-precise+kf:min_cutoff=0.5:beta=8:d_cutoff=2",
]
KINDS = ["normal", "normal", "normal", "nan", "inf", "short", "duplicate", "past", "future", "jump", "beyond", "stall"]

event = st.tuples(
    st.sampled_from(KINDS),
    st.floats(0.005, 0.08),  # time to the next sample
    st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
)


def build_events(spec):
    events, t, last = [], 0.0, np.zeros(3)
    for kind, gap, values in spec:
        t += gap
        q = last + 0.05 * np.array(values)
        stamp = t
        if kind == "nan":
            q = q.copy()
            q[1] = np.nan
        elif kind == "inf":
            q = np.full(3, np.inf)
        elif kind == "short":
            q = q[:2]
        elif kind == "duplicate" and events:
            stamp = events[-1][0]
        elif kind == "past":
            stamp = t - 0.5
        elif kind == "future":
            stamp = t + 1e4
        elif kind == "jump":
            q = 1.4 * np.sign(np.array(values) + 1e-9)
        elif kind == "beyond":
            q = 5.0 * np.array(values)
        elif kind == "stall":
            t += 0.5
            stamp = t
        if kind in ("normal", "jump", "stall") and np.all(np.isfinite(q)):
            last = np.clip(q, -1.4, 1.4)
        events.append((stamp, t, q))
    return events, t + 0.3


def run_hostile(method, spec):
    lim = bounded_limits()
    follower = make_follower(method, lim, 30.0, 200.0)
    events, t_end = build_events(spec)
    follower.reset(0.0, np.zeros(3))
    times = np.arange(0.0, t_end, 1e-3)
    states = np.empty((len(times), 3, 3))
    k = 0
    for n, t in enumerate(times):
        while k < len(events) and events[k][1] <= t:
            stamp, _, q = events[k]
            try:
                follower.push(stamp, q)
            except InvalidTargetError:
                pass
            k += 1
        states[n] = follower.state(t)
    assert_feasible_and_c2(states, 1e-3, lim)


#: streams per method: the default run keeps a quick sample; the slow suite runs >= 2 000 streams in all
DEFAULT_STREAMS = 25
SLOW_STREAMS = 350  # x 8 methods = 2 800 streams


def _run_streams(method: str, count: int, max_events: int) -> int:
    """Run ``count`` hypothesis streams (derandomized: the same streams on every run and machine) and
    return how many were run, so the count is checked rather than assumed."""
    ran = 0

    @settings(
        max_examples=count, deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.too_slow]
    )
    @given(spec=st.lists(event, min_size=3, max_size=max_events))
    def one(spec: list) -> None:
        nonlocal ran
        ran += 1
        run_hostile(method, spec)

    one()
    return ran


@pytest.mark.parametrize("method", METHODS)
def test_hostile_streams_stay_feasible(method: str) -> None:
    assert _run_streams(method, DEFAULT_STREAMS, 25) >= DEFAULT_STREAMS


@pytest.mark.slow
@pytest.mark.timeout(1200)  # ~2 min per method measured on the shared 2-core VM
@pytest.mark.parametrize("method", METHODS)
def test_thousands_of_hostile_streams_stay_feasible(method: str) -> None:
    assert _run_streams(method, SLOW_STREAMS, 40) >= SLOW_STREAMS
