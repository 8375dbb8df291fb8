"""Minimal followers for the benchmark tests (the real methods come from ``uttg_collect.methods``)."""

from __future__ import annotations

import numpy as np

from uttg_collect.trajectory.follower import Follower, State
from uttg_collect.trajectory.limits import JointLimits


class HoldFollower(Follower):
    """Zero-order hold: the newest input until the next one."""

    def _reset(self, t: float, q: np.ndarray) -> None:
        self._q = q

    def _push(self, t: float, q: np.ndarray) -> None:
        self._q = q

    def _state(self, t: float) -> State:
        zero = np.zeros_like(self._q)
        return self._q.copy(), zero, zero


class DelayedLinearFollower(Follower):
    """Causal linear interpolation: moves from the previous input to the newest over one input period."""

    def __init__(self, limits: JointLimits, period: float) -> None:
        super().__init__(limits)
        self.period = period

    def _reset(self, t: float, q: np.ndarray) -> None:
        self._from, self._to, self._t0 = q, q, t

    def _push(self, t: float, q: np.ndarray) -> None:
        self._from, self._to, self._t0 = self._state(t)[0], q, t

    def _state(self, t: float) -> State:
        s = float(np.clip((t - self._t0) / self.period, 0.0, 1.0))
        vel = (self._to - self._from) / self.period if s < 1.0 else np.zeros_like(self._to)
        return self._from + s * (self._to - self._from), vel, np.zeros_like(self._to)


def simple_factory(spec: str, limits: JointLimits, rate_in: float, rate_out: float) -> Follower:
    if spec == "zoh":
        return HoldFollower(limits)
    if spec == "linear":
        return DelayedLinearFollower(limits, 1.0 / rate_in)
    raise ValueError(f"unknown test method {spec!r}")
