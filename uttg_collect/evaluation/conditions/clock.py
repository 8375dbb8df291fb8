"""Device stamps as the WebXR source makes them: the device's frame time mapped through an estimated offset.

A device stamps each pose with its own clock (``τ + offset``, the XRFrame time). The server cannot know the
offset; it runs the ping/pong handshake of :mod:`uttg_collect.sources.webxr.server` over the *same* link
(a burst of :data:`PING_BURST` pings at connect, then one every :data:`PING_INTERVAL_S`), each direction
with the condition's own delay, jitter and loss, and feeds the exchanges to the real estimator
(:class:`~uttg_collect.sources.webxr.clock_sync.ClockSync`). A pose arriving at ``a`` is mapped with the
estimate of the exchanges whose pong came back by ``a``, then, as the source does, kept no later than its
arrival and increasing. A pose arriving before the first pong is dropped (``dropped_unsynced``). The
estimator never sees the true offset; it only sees the four stamps of each exchange.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uttg_collect.evaluation.conditions.network import gilbert_elliott
from uttg_collect.sources.webxr.clock_sync import ClockSync
from uttg_collect.sources.webxr.server import PING_BURST, PING_BURST_GAP_S, PING_INTERVAL_S

#: device clock minus server clock [s]; any value works, the estimator must find it
TRUE_OFFSET_S = 1234.5678
#: the page connects this long before the first pose [s] (it sends poses once the session starts)
CONNECT_LEAD_S = 0.5
#: the page's time from receiving a ping to sending its pong [s] (one event-loop turn)
TURNAROUND_S = (0.0001, 0.001)


@dataclass(frozen=True)
class DeviceStamps:
    """Per pose: the server-clock stamp, whether it is usable (synced), and the estimate's error at it."""

    stamps: np.ndarray  # (K,) [s, server clock]
    synced: np.ndarray  # (K,) bool
    offset_error: np.ndarray  # (K,) estimated minus true offset [s]; nan where not synced
    exchanges: int


def _one_way(cond, n: int, rng: np.random.Generator) -> np.ndarray:
    """Delays of ``n`` independent messages over the condition's link (delay, jitter, retransmission)."""
    delays = cond.delay_s + cond.jitter.draw(n, rng)
    lost = gilbert_elliott(n, cond.loss, cond.loss_burst, rng)
    return np.where(lost, delays + cond.retransmit_s, delays) if cond.transport == "tcp" else delays


def device_stamps(cond, tau: np.ndarray, arrivals: np.ndarray, rng: np.random.Generator) -> DeviceStamps:
    """Stamps of poses sampled at ``tau`` (server clock) that arrived at ``arrivals`` (increasing)."""
    start = float(tau[0]) - CONNECT_LEAD_S
    burst = start + PING_BURST_GAP_S * np.arange(PING_BURST)
    steady = np.arange(burst[-1] + PING_INTERVAL_S, float(arrivals.max()) + PING_INTERVAL_S, PING_INTERVAL_S)
    t0 = np.concatenate([burst, steady])
    t1 = t0 + _one_way(cond, len(t0), rng) + TRUE_OFFSET_S
    t2 = t1 + rng.uniform(*TURNAROUND_S, len(t0))
    t3 = t2 - TRUE_OFFSET_S + _one_way(cond, len(t0), rng)
    order = np.argsort(t3, kind="stable")
    sync = ClockSync()
    stamps = np.full(len(tau), np.nan)
    synced = np.zeros(len(tau), dtype=bool)
    error = np.full(len(tau), np.nan)
    j, last = 0, -np.inf
    for k in np.argsort(arrivals, kind="stable"):
        while j < len(order) and t3[order[j]] <= arrivals[k]:
            i = order[j]
            sync.add(float(t0[i]), float(t1[i]), float(t2[i]), float(t3[i]))
            j += 1
        if not sync.ready:
            continue
        stamp = min(sync.to_server(float(tau[k]) + TRUE_OFFSET_S), float(arrivals[k]))
        stamp = max(stamp, last + 1e-6)
        last = stamps[k] = stamp
        synced[k] = True
        error[k] = sync.offset - TRUE_OFFSET_S
    return DeviceStamps(stamps, synced, error, sync.count)
