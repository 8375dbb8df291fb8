"""``send_action`` as an input source of the command pipeline (in the servo process).

Each action LeRobot sends arrives stamped with the time ``send_action`` was called (``perf_counter``, the
same clock in every process on Linux), so the predictor and the follower see when the operator or the policy
issued it, not when the pipe delivered it. The stamp becomes pipeline time when the input thread polls, on
the clock's current epoch: an action sent before the pipeline started again (a new epoch) is from the
previous part and is dropped (counted as ``before_restart``).
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable

import numpy as np

from uttg_collect.sources.base import Sample, Source


class ActionSource(Source):
    name = "send_action"
    kind = "joints"
    live = True

    def __init__(self, rate_in: float, epoch: Callable[[], float]) -> None:
        """``epoch``: the pipeline clock's ``perf_counter`` value of time 0, read at each poll."""
        super().__init__()
        self._rate_in = float(rate_in)
        self._epoch = epoch
        self._pending: deque[tuple[float, np.ndarray]] = deque(maxlen=1024)
        self._arrived = threading.Event()
        self._seq = 0

    @property
    def nominal_rate(self) -> float:
        return self._rate_in

    def put(self, sent: float, q: np.ndarray) -> None:
        """An action sent at ``perf_counter`` time ``sent`` (SI units, model order)."""
        if len(self._pending) == self._pending.maxlen:
            self.count("dropped_full")
        self._pending.append((sent, np.asarray(q, dtype=float)))
        self._arrived.set()

    def poll(self, now: float) -> list[Sample]:
        """What arrived; stamped when it was sent, and never later than ``now`` (an action put while the
        input thread was between reading the clock and polling is not from the future)."""
        samples = []
        epoch = self._epoch()
        while self._pending:
            sent, q = self._pending.popleft()
            t = sent - epoch
            if t < 0.0:
                self.count("before_restart")
                continue
            self._seq += 1
            samples.append(Sample(t=t, t_arrival=min(t, now), q=q, seq=self._seq))
        return samples

    def wait(self, timeout: float) -> None:
        self._arrived.wait(timeout)
        self._arrived.clear()
