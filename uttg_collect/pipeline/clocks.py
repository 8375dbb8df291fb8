"""The two time bases of the pipeline, and the mapping of a source's own clock onto them.

- Simulated clock: time is the episode's simulated time; nothing sleeps, so an episode runs as fast as the
  machine allows and gives the same result on any machine (scripted and replay sources, tests, benchmarks).
- Wall clock: time is ``perf_counter`` since the episode started; the servo thread sleeps until each tick and
  spins the last fraction of a millisecond, which is what keeps the tick jitter well under a millisecond.

This package is the only place that knows which one is in use; everything below takes time as an argument.
"""

from __future__ import annotations

import gc
import math
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager


class SimClock:
    """Episode time advanced explicitly by the loop (``set``); ``now()`` never moves on its own."""

    kind = "sim"

    def __init__(self) -> None:
        self._t = 0.0

    def now(self) -> float:
        return self._t

    def set(self, t: float) -> None:
        self._t = float(t)


class WallClock:
    """Seconds since ``start()`` on ``time.perf_counter``, with a precise ``sleep_until``."""

    kind = "wall"

    def __init__(self, spin_s: float = 0.0006) -> None:
        self.spin_s = spin_s
        self._t0 = time.perf_counter()

    def start(self) -> None:
        self._t0 = time.perf_counter()

    @property
    def epoch(self) -> float:
        """``perf_counter`` value of pipeline time 0 (the same clock in every process on Linux)."""
        return self._t0

    def now(self) -> float:
        return time.perf_counter() - self._t0

    def sleep_until(self, t: float) -> float:
        """Return at pipeline time ``t`` (or at once if it passed); returns how late that was [s].

        Coarse ``time.sleep`` up to ``spin_s`` before the deadline, then yield-spin (``sleep(0)`` releases the
        GIL so other threads keep running) until it.
        """
        deadline = self._t0 + t
        remaining = deadline - time.perf_counter()
        if remaining > self.spin_s:
            time.sleep(remaining - self.spin_s)
        while True:
            now = time.perf_counter()
            if now >= deadline:
                return now - deadline
            time.sleep(0)


class ClockMapper:
    """Maps time stamps from a source's own clock (a headset, another PC) onto pipeline time.

    The offset is the smallest ``arrival - stamp`` seen so far: the least-delayed sample defines it, so
    network jitter does not leak into the stamps, and the mapped stamp is never later than the arrival. The
    offset may creep up by ``drift`` seconds per second so that a slowly drifting sender clock is followed.
    Mapped stamps strictly increase (the follower needs that): when a less-delayed sample lowers the offset by
    more than the stamps' spacing (a burst sent 0.5 ms apart, delays jittering by ms), it is mapped just after
    the previous one; only samples that share an arrival stamp are mapped past it, by ``MIN_STEP_S`` each.
    """

    #: the least spacing of two mapped stamps [s]
    MIN_STEP_S = 1e-6

    def __init__(self, drift: float = 1e-4) -> None:
        self.drift = drift
        self._offset: float | None = None
        self._last_arrival = 0.0
        self._last_mapped = -math.inf

    def reset(self) -> None:
        self._offset = None
        self._last_mapped = -math.inf

    def map(self, stamp: float, arrival: float) -> float:
        candidate = arrival - stamp
        if self._offset is None:
            self._offset = candidate
        else:
            self._offset = min(self._offset + self.drift * max(0.0, arrival - self._last_arrival), candidate)
        self._last_arrival = arrival
        # order first: two samples can share an arrival stamp (one poll), and the follower refuses a tie
        mapped = max(min(stamp + self._offset, arrival), self._last_mapped + self.MIN_STEP_S)
        self._last_mapped = mapped
        return mapped


@contextmanager
def responsive_threads(interval_s: float = 2e-4) -> Iterator[None]:
    """While live threads run: a short thread switch interval (the default 5 ms is a whole tick) and no
    cyclic garbage collection (a full collection over the millions of objects torch and LeRobot bring
    stops every thread for milliseconds; reference counting still frees everything that is not a cycle).
    """
    previous = sys.getswitchinterval()
    gc_was_enabled = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    sys.setswitchinterval(interval_s)
    try:
        yield
    finally:
        sys.setswitchinterval(previous)
        gc.unfreeze()
        if gc_was_enabled:
            gc.enable()
