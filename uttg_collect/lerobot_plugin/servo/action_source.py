"""``send_action`` as an input source of the command pipeline (in the servo process).

Each action LeRobot sends arrives stamped with the time ``send_action`` was called (``perf_counter``, the
same clock in every process on Linux, mapped onto pipeline time by the host), so the predictor and the
follower see when the operator or the policy issued it, not when the pipe delivered it.
"""

from __future__ import annotations

import numpy as np

from uttg_collect.sources.base import Sample, Source
from uttg_collect.sources.inbox import SampleInbox


class ActionSource(Source):
    name = "send_action"
    kind = "joints"
    live = True

    def __init__(self, rate_in: float) -> None:
        super().__init__()
        self._rate_in = float(rate_in)
        self._inbox = SampleInbox(maxlen=1024)
        self._seq = 0

    @property
    def nominal_rate(self) -> float:
        return self._rate_in

    def put(self, t: float, q: np.ndarray) -> None:
        """An action sent at pipeline time ``t`` (SI units, model order)."""
        self._seq += 1
        if self._inbox.put(Sample(t=t, t_arrival=t, q=np.asarray(q, dtype=float), seq=self._seq)):
            self.count("dropped_full")

    def poll(self, now: float) -> list[Sample]:
        return self._inbox.drain()

    def wait(self, timeout: float) -> None:
        self._inbox.wait(timeout)
