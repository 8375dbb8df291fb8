"""Device <-> server clock offset from ping/pong exchanges (NTP's on-wire rule with a minimum-RTT filter).

The server stamps a ping when it leaves (``t0``) and its pong when it comes back (``t3``); the page stamps the
ping's arrival (``t1``) and the pong's departure (``t2``) on its own clock. For one exchange

    offset = ((t1 - t0) + (t2 - t3)) / 2        (device clock minus server clock)
    rtt    = (t3 - t0) - (t2 - t1)

and the offset is exact when the two one-way delays are equal; its error is half their difference, at most
``rtt / 2``. Wi-Fi delays are mostly queueing, which grows both the RTT and the asymmetry, so the exchange
with the smallest RTT in a recent window is the one trusted (its error bound is the smallest). The window
is short enough (:data:`WINDOW_S`) to follow a device clock drifting by tens of ppm. A delay asymmetry that
never goes away (a link 10 ms slower one way at every moment) cannot be seen by any two-way exchange; it
stays in the estimate as half its size.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

#: exchanges older than this [s] (server clock) are forgotten, so a drifting device clock is followed
WINDOW_S = 30.0
#: a pong whose RTT exceeds this [s] is useless for the estimate and is dropped as ``bad_pong``
MAX_RTT_S = 2.0


@dataclass(frozen=True)
class Exchange:
    t0: float  # server send [s, server clock]
    rtt: float
    offset: float  # device minus server [s]


class ClockSync:
    """The offset estimate of one connection; ``add`` each pong, ``to_server`` each device stamp."""

    def __init__(self, window_s: float = WINDOW_S) -> None:
        self.window_s = window_s
        self._exchanges: deque[Exchange] = deque()
        self._rtts: deque[float] = deque(maxlen=256)
        self.count = 0

    def add(self, t0: float, t1: float, t2: float, t3: float) -> bool:
        """Record one exchange; False (ignored) when its stamps are inconsistent or its RTT is too long."""
        rtt = (t3 - t0) - (t2 - t1)
        if not (t3 >= t0 and t2 >= t1 and 0.0 <= rtt <= MAX_RTT_S):
            return False
        self._exchanges.append(Exchange(t0, rtt, ((t1 - t0) + (t2 - t3)) / 2.0))
        while self._exchanges and self._exchanges[0].t0 < t3 - self.window_s:
            self._exchanges.popleft()
        self._rtts.append(rtt)
        self.count += 1
        return True

    @property
    def ready(self) -> bool:
        return bool(self._exchanges)

    def best(self) -> Exchange:
        """The minimum-RTT exchange of the window (``ready`` first)."""
        return min(self._exchanges, key=lambda e: e.rtt)

    @property
    def offset(self) -> float:
        """Device clock minus server clock [s]."""
        return self.best().offset

    def to_server(self, t_device: float) -> float:
        return t_device - self.offset

    def summary(self) -> dict[str, float | int | None]:
        """JSON-able figures for the episode metadata (milliseconds)."""
        if not self.ready:
            return {"exchanges": self.count, "offset_ms": None, "rtt_ms_min": None, "rtt_ms_p50": None}
        best = self.best()
        return {
            "exchanges": self.count,
            "offset_ms": round(1e3 * best.offset, 4),
            "error_bound_ms": round(1e3 * best.rtt / 2.0, 4),
            "rtt_ms_min": round(1e3 * best.rtt, 4),
            "rtt_ms_p50": round(1e3 * float(np.median(self._rtts)), 4),
        }
