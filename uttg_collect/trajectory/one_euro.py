"""The One Euro filter (Casiez, Roussel, Vogel, CHI 2012) on the input samples, then causal linear interpolation.

A baseline, not part of UTTG: a first-order low-pass per joint whose cutoff rises with the (itself low-passed)
speed, ``fc = min_cutoff + beta * |dx_hat|``, so it smooths hard when the operator is slow (encoder ticks,
tremor, tracking noise) and lags little when the operator moves. Each step uses the real spacing of the
samples' time stamps, so irregular streams are filtered as the paper intends. Written here from the paper's
equations (no dependency; the ``OneEuroFilter`` package on PyPI is not locked in this project) and checked
against the ground-truth table that the reference implementation (casiez/OneEuroFilter) publishes.

Defaults are the reference implementation's: ``min_cutoff = 1.0`` Hz, ``beta = 0.0``, ``d_cutoff = 1.0`` Hz.
"""

from __future__ import annotations

import math

import numpy as np

from uttg_collect.trajectory.baselines import LinearInterpolation
from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.types import FloatArray


def smoothing_factor(cutoff: FloatArray | float, dt: float) -> FloatArray | float:
    """alpha of the exponential smoother equivalent to a first-order low-pass at ``cutoff`` Hz over ``dt`` s."""
    tau = 1.0 / (2.0 * math.pi * np.asarray(cutoff, dtype=float))
    return 1.0 / (1.0 + tau / dt)


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {value}")
    return value


class OneEuroFilter:
    """One Euro filter over a vector (each element filtered on its own), fed time-stamped samples in order."""

    def __init__(self, min_cutoff: float = 1.0, beta: float = 0.0, d_cutoff: float = 1.0) -> None:
        self.min_cutoff = _positive("min_cutoff", min_cutoff)
        self.d_cutoff = _positive("d_cutoff", d_cutoff)
        beta = float(beta)
        if not (math.isfinite(beta) and beta >= 0.0):  # 0 is allowed: a plain low-pass at min_cutoff
            raise ValueError(f"beta must be a finite number >= 0, got {beta}")
        self.beta = beta
        self.reset()

    def reset(self) -> None:
        """Forget the history: the next sample passes through unchanged."""
        self._t: float | None = None
        self._x: FloatArray | None = None
        self._dx: FloatArray | None = None

    @property
    def speed(self) -> FloatArray | float:
        """The low-passed speed estimate ``dx_hat`` [units/s] (0 before the second sample)."""
        return 0.0 if self._dx is None else self._dx.copy()

    def __call__(self, t: float, x: FloatArray) -> FloatArray:
        """The filtered value of sample ``x`` stamped ``t`` [s]; stamps must increase."""
        x = np.asarray(x, dtype=float)
        if self._t is None or self._x is None or self._dx is None:
            self._t, self._x, self._dx = float(t), x.copy(), np.zeros_like(x)
            return x.copy()
        dt = float(t) - self._t
        if not dt > 0.0:
            raise ValueError(f"time stamps must increase: {t} after {self._t}")
        # Speed of the raw sample against the previous estimate, low-passed at d_cutoff (paper, Fig. 4).
        speed = (x - self._x) / dt
        a_d = smoothing_factor(self.d_cutoff, dt)
        self._dx = self._dx + a_d * (speed - self._dx)
        a = smoothing_factor(self.min_cutoff + self.beta * np.abs(self._dx), dt)
        self._x = self._x + a * (x - self._x)
        self._t = float(t)
        return self._x.copy()


class OneEuroInterpolation(LinearInterpolation):
    """``oneeuro``: each accepted sample goes through :class:`OneEuroFilter`, then the ``linear`` baseline.

    The filter starts on the first sample after ``reset`` (as the reference does), not on the robot's rest
    position, so the first target is not dragged toward where the robot happened to be. Filtered targets are
    convex combinations of clipped samples and so stay within the position limits.
    """

    def __init__(
        self,
        limits: JointLimits,
        input_period: float,
        min_cutoff: float = 1.0,
        beta: float = 0.0,
        d_cutoff: float = 1.0,
    ) -> None:
        super().__init__(limits, input_period)
        self.filter = OneEuroFilter(min_cutoff, beta, d_cutoff)

    def _reset(self, t: float, q: FloatArray) -> None:
        self.filter.reset()
        super()._reset(t, q)

    def _push(self, t: float, q: FloatArray) -> None:
        super()._push(t, self.filter(t, q))
