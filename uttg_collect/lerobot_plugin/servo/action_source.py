"""``send_action`` as an input source of the command pipeline (in the servo process).

Each action LeRobot sends arrives stamped with the time ``send_action`` was called (``perf_counter``, the
same clock in every process on Linux, mapped onto pipeline time by the host), so the predictor and the
follower see when the operator or the policy issued it, not when the pipe delivered it.
"""

from __future__ import annotations

import threading
from collections import deque

import numpy as np

from uttg_collect.sources.base import Sample, Source


class ActionSource(Source):
    name = "send_action"
    kind = "joints"
    live = True

    def __init__(self, rate_in: float) -> None:
        super().__init__()
        self._rate_in = float(rate_in)
        self._pending: deque[tuple[float, np.ndarray]] = deque(maxlen=1024)
        self._arrived = threading.Event()
        self._seq = 0

    @property
    def nominal_rate(self) -> float:
        return self._rate_in

    def put(self, t: float, q: np.ndarray) -> None:
        """An action sent at pipeline time ``t`` (SI units, model order)."""
        if len(self._pending) == self._pending.maxlen:
            self.count("dropped_full")
        self._pending.append((t, np.asarray(q, dtype=float)))
        self._arrived.set()

    def poll(self, now: float) -> list[Sample]:
        """What arrived; stamped when it was sent, and never later than ``now`` (an action put while the
        input thread was between reading the clock and polling is not from the future)."""
        samples = []
        while self._pending:
            t, q = self._pending.popleft()
            self._seq += 1
            samples.append(Sample(t=t, t_arrival=min(t, now), q=q, seq=self._seq))
        return samples

    def wait(self, timeout: float) -> None:
        self._arrived.wait(timeout)
        self._arrived.clear()
