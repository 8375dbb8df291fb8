"""Input watchdog and rest detection: what keeps the robot safe when the operator's input stops.

The trajectory generator ends every plan at rest, so once no new input is pushed the command comes to rest
within the limits by itself; the watchdog's job is to notice the stall (no accepted input for ``timeout_s``)
or a dead source, stop feeding the follower, and tell the episode when the command is at rest.
"""

from __future__ import annotations

import numpy as np


class InputWatchdog:
    """Tracks the time of the last accepted input; ``stalled(t)`` after ``timeout_s`` without one."""

    def __init__(self, timeout_s: float = 0.5) -> None:
        if timeout_s <= 0:
            raise ValueError(f"watchdog timeout must be > 0 s, got {timeout_s}")
        self.timeout_s = timeout_s
        self.reset(0.0)

    def reset(self, t: float) -> None:
        self._last = float(t)
        self._stalled = False
        self.stalls = 0
        self.seen_input = False

    def feed(self, t: float) -> None:
        self._last = max(self._last, float(t))
        self.seen_input = True
        self._stalled = False

    def stalled(self, t: float) -> bool:
        """True while no input was accepted for ``timeout_s``; counts each new stall once."""
        stalled = self.seen_input and t - self._last > self.timeout_s
        if stalled and not self._stalled:
            self.stalls += 1
        self._stalled = stalled
        return stalled


class RestDetector:
    """The command is at rest when no joint moved more than ``tol`` per tick for ``hold_s``."""

    def __init__(self, output_period: float, tol: float = 1e-6, hold_s: float = 0.05) -> None:
        self.tol = tol
        self.needed = max(1, int(round(hold_s / output_period)))
        self.reset()

    def reset(self) -> None:
        self._previous: np.ndarray | None = None
        self._still = 0

    def update(self, q: np.ndarray) -> bool:
        if self._previous is not None and float(np.max(np.abs(q - self._previous))) <= self.tol:
            self._still += 1
        else:
            self._still = 0
        self._previous = np.array(q, dtype=float)
        return self._still >= self.needed
