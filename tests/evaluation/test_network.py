"""Statistics of the network model over long seeded draws, and exact delivery cases."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uttg_collect.evaluation.conditions.network import Jitter, deliver, gilbert_elliott, parse_jitter


def runs_of(mask: np.ndarray) -> np.ndarray:
    """Lengths of the runs of True in ``mask``."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)


@pytest.mark.parametrize(("loss", "burst"), [(0.01, 4.0), (0.05, 1.0), (0.2, 10.0)])
def test_gilbert_elliott_rate_and_burst_length(loss, burst):
    lost = gilbert_elliott(400_000, loss, burst, np.random.default_rng(7))
    bursts = runs_of(lost)
    assert lost.mean() == pytest.approx(loss, rel=0.08)
    assert bursts.mean() == pytest.approx(burst, rel=0.08)
    # Bad-state sojourn is geometric: a burst of exactly one message has probability 1 / burst
    assert np.mean(bursts == 1) == pytest.approx(1.0 / burst, abs=0.03)


def test_gilbert_elliott_is_seeded_and_refuses_impossible_chains():
    a = gilbert_elliott(1000, 0.1, 3.0, np.random.default_rng(1))
    assert np.array_equal(a, gilbert_elliott(1000, 0.1, 3.0, np.random.default_rng(1)))
    assert not gilbert_elliott(1000, 0.0, 3.0, np.random.default_rng(1)).any()
    with pytest.raises(ValueError, match="longer bursts"):
        gilbert_elliott(10, 0.9, 1.0, np.random.default_rng(1))


def test_lognormal_jitter_median_and_p99():
    d = Jitter("lognormal", median_s=0.007, p99_s=0.060).draw(400_000, np.random.default_rng(3))
    assert np.median(d) == pytest.approx(0.007, rel=0.02)
    assert np.percentile(d, 99) == pytest.approx(0.060, rel=0.03)
    assert d.min() > 0


def test_parse_jitter():
    assert parse_jitter("none") == Jitter()
    assert parse_jitter("uniform:ms=2") == Jitter("uniform", width_s=0.002)
    assert parse_jitter("lognormal:median=7:p99=60").p99_s == pytest.approx(0.06)
    u = parse_jitter("uniform:ms=2").draw(1000, np.random.default_rng(0))
    assert 0 <= u.min() and u.max() <= 0.002
    for bad in ("gauss:ms=1", "uniform", "lognormal:median=9:p99=3", "uniform:ms=x"):
        with pytest.raises(ValueError):
            parse_jitter(bad)


def test_tcp_holds_back_and_merges_behind_a_retransmission():
    send = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    lost = np.array([False, True, False, False, False])
    got = deliver(send, np.full(5, 0.01), lost, "tcp", retransmit_s=0.25)
    # message 1 comes back at 0.36 and holds 2 and 3 (0.21, 0.31) behind it; 4 arrives on its own at 0.41
    assert got.arrivals == pytest.approx([0.01, 0.36, 0.36, 0.36, 0.41])
    assert got.kept.tolist() == [True, False, False, True, True]  # a newest-wins reader sees only message 3


def test_udp_drops_lost_and_overtaken_messages():
    send = np.array([0.0, 0.1, 0.2, 0.3])
    delays = np.array([0.01, 0.25, 0.01, 0.01])  # message 1 is overtaken by 2 and 3
    got = deliver(send, delays, np.array([False, False, False, True]), "udp")
    assert got.kept.tolist() == [True, False, True, False]


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.0, 0.5), min_size=1, max_size=60), st.integers(0, 2**32 - 1))
def test_delivery_is_in_order_and_never_early(delays, seed):
    n = len(delays)
    send = np.arange(n) / 30.0
    lost = np.random.default_rng(seed).random(n) < 0.2
    for transport in ("tcp", "udp"):
        got = deliver(send, np.array(delays), lost, transport)
        a = got.arrivals[got.kept]
        assert np.all(np.diff(a) > 0)  # what the reader gets is in send order, one message per instant
        assert np.all(got.arrivals >= send + np.array(delays) - 1e-12)
        if transport == "tcp":
            assert got.kept[-1]  # nothing is lost end to end: the newest message always gets through
