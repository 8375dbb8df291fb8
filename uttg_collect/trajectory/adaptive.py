"""Speed-adaptive smoothing for the rapid-mode generator: One Euro's principle inside the plan.

The One Euro filter (Casiez et al., CHI 2012) is a first-order low-pass whose cutoff rises with the speed,
``fc = min_cutoff + beta * |dx_hat|``: hard smoothing where the operator is slow (encoder ticks, tremor,
tracking noise), little lag where the operator moves. Here the same rule sets, per joint, how far each
re-plan trusts the new knot targets against the running plan's own continuation:

    target_k <- prior_k + g * (target_k - prior_k),   g = 1 / (1 + 1 / (2 pi fc dt))

with ``prior_k`` the running plan at knot time ``t_k`` and ``dt`` the time since the previous re-plan.
This is the closed-form optimum of a per-joint data weight against a prior term, ``g (s - q)^2 + (1 - g)
(s - p)^2`` (the shared-knot spline solver cannot give each joint its own weight), and it is One Euro's
exponential smoother with the previous estimate replaced by the running plan: that prior already carries
the operator's velocity, so the filter lags less than One Euro on the raw samples. The spline then fits
the blended targets from the exact running state, so C2 and the limits are untouched.

``dx_hat`` is One Euro's speed: the finite difference of the raw samples over their stamps, low-passed at
``d_cutoff`` Hz. Pure numpy, time passed in.
"""

from __future__ import annotations

import math

import numpy as np


def smoothing_gain(cutoff: np.ndarray | float, dt: float) -> np.ndarray:
    """Gain of a first-order low-pass at ``cutoff`` Hz over a step of ``dt`` s (One Euro's alpha), in (0, 1)."""
    cutoff = np.asarray(cutoff, dtype=float)
    return 1.0 / (1.0 + 1.0 / (2.0 * math.pi * cutoff * max(float(dt), 1e-12)))


def adaptive_gain(speed: np.ndarray, dt: float, min_cutoff: float, beta: float) -> np.ndarray:
    """Per-joint gain ``(J,)`` for a re-plan ``dt`` s after the previous one: rises with ``|speed|`` [rad/s]."""
    return smoothing_gain(min_cutoff + beta * np.abs(speed), dt)


class SpeedEstimator:
    """One Euro's speed estimate: raw sample-to-sample speed, low-passed at ``d_cutoff`` Hz, per joint."""

    def __init__(self, d_cutoff: float = 1.0) -> None:
        if not (math.isfinite(d_cutoff) and d_cutoff > 0):
            raise ValueError(f"d_cutoff must be a finite number > 0 Hz, got {d_cutoff}")
        self.d_cutoff = float(d_cutoff)
        self.reset()

    def reset(self) -> None:
        self._t: float | None = None
        self._q: np.ndarray | None = None
        self.speed: np.ndarray | None = None  # (J,) [rad/s], None before the first sample

    def update(self, t: float, q: np.ndarray) -> np.ndarray:
        """Add sample ``q`` stamped ``t`` (stamps increase); returns the speed estimate ``(J,)``."""
        q = np.asarray(q, dtype=float)
        if self._q is None or self._t is None or self.speed is None:
            self._t, self._q, self.speed = float(t), q.copy(), np.zeros_like(q)
            return self.speed.copy()
        dt = float(t) - self._t
        if dt > 0:
            raw = (q - self._q) / dt
            self.speed = self.speed + smoothing_gain(self.d_cutoff, dt) * (raw - self.speed)
        self._t, self._q = float(t), q.copy()
        return self.speed.copy()
