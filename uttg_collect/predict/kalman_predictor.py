"""Kalman-filter motion predictor for operator input (spec §6), built on filterpy.

One filter per joint, identical in structure and independent, stacked block-diagonally into a single
filterpy ``KalmanFilter`` so a whole input sample is one vectorized update (no Python loop over joints).
Constant-velocity (white-acceleration) or constant-acceleration (white-jerk) model; the step uses the
samples' own time stamps, clamped to [0.2, 5] input periods; a longer gap resets the filter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter


@dataclass(frozen=True)
class PredictorConfig:
    input_period: float = 1.0 / 30.0  # nominal T_in [s]
    model: str = "cv"  # "cv" (constant velocity) or "ca" (constant acceleration)
    measurement_std: float = 0.002  # sigma_z [rad]: input noise (encoder ticks, hand-tracking jitter)
    process_noise: float = 5.0  # q_c: spectral density of the white acceleration [rad^2/s^3] (jerk for "ca")
    initial_velocity_std: float = 1.0  # [rad/s]
    min_samples: int = 3  # predictions start after this many samples
    # Cross-fade from the previous sample's prediction to the new one over this many input periods, so
    # the predicted path moves continuously instead of jumping by the innovation at every sample (0 = off).
    blend_periods: float = 0.0

    def __post_init__(self) -> None:
        if self.model not in ("cv", "ca"):
            raise ValueError(f"predictor model must be 'cv' or 'ca', got {self.model!r}")
        if not (self.input_period > 0 and self.measurement_std > 0 and self.process_noise > 0):
            raise ValueError("input_period, measurement_std and process_noise must be > 0")

    @property
    def order(self) -> int:
        return 2 if self.model == "cv" else 3


def _transition(dt: float, order: int) -> np.ndarray:
    if order == 2:
        return np.array([[1.0, dt], [0.0, 1.0]])
    return np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])


def _process_noise(dt: float, order: int, q_c: float) -> np.ndarray:
    """Discretized continuous white-noise model (white acceleration for CV, white jerk for CA)."""
    if order == 2:
        return q_c * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    return q_c * np.array(
        [[dt**5 / 20, dt**4 / 8, dt**3 / 6], [dt**4 / 8, dt**3 / 3, dt**2 / 2], [dt**3 / 6, dt**2 / 2, dt]]
    )


class KalmanPredictor:
    """``update(t, q)`` per input sample; ``predict(t)`` gives the expected input at absolute time ``t``."""

    def __init__(self, num_joints: int, config: PredictorConfig | None = None) -> None:
        self.config = config or PredictorConfig()
        self.num_joints = num_joints
        order = self.config.order
        self._eye = np.eye(num_joints)
        self._filter = KalmanFilter(dim_x=order * num_joints, dim_z=num_joints)
        self._filter.H = np.kron(self._eye, np.eye(1, order))
        self._filter.R = np.eye(num_joints) * self.config.measurement_std**2
        self.resets = 0
        self.reset()

    def reset(self) -> None:
        self._t: float | None = None
        self._previous: tuple[float, np.ndarray] | None = None
        self._samples = 0

    @property
    def ready(self) -> bool:
        return self._samples >= self.config.min_samples

    def _block(self, small: np.ndarray) -> np.ndarray:
        return np.kron(self._eye, small)

    def update(self, t: float, q: np.ndarray) -> None:
        cfg = self.config
        order = cfg.order
        q = np.asarray(q, dtype=float)
        if self._t is not None and t - self._t > 5.0 * cfg.input_period:
            self.reset()
            self.resets += 1
        self._previous = None if self._t is None else (self._t, self._filter.x.copy())
        if self._t is None:
            x = np.zeros((self.num_joints, order))
            x[:, 0] = q
            self._filter.x = x.reshape(-1, 1)
            p0 = np.diag([cfg.measurement_std**2, cfg.initial_velocity_std**2, 100.0][:order])
            self._filter.P = self._block(p0)
        else:
            dt = float(np.clip(t - self._t, 0.2 * cfg.input_period, 5.0 * cfg.input_period))
            self._filter.predict(F=self._block(_transition(dt, order)), Q=self._block(_process_noise(dt, order, cfg.process_noise)))
            self._filter.update(q.reshape(-1, 1))
        self._t = float(t)
        self._samples += 1

    def _extrapolate(self, stamp: float, x: np.ndarray, t: float) -> np.ndarray:
        h = max(float(t) - stamp, 0.0)
        state = x.reshape(self.num_joints, self.config.order)
        out = state[:, 0] + h * state[:, 1]
        if self.config.order == 3:
            out = out + 0.5 * h * h * state[:, 2]
        return out

    def predict(self, t: float, now: float | None = None) -> np.ndarray | None:
        """Expected input at time ``t`` (extrapolated from the last sample), or None while not ready.

        With ``blend_periods`` > 0 and ``now`` given, the prediction cross-fades from the one made before
        the newest sample to the current one as ``now`` advances past that sample.
        """
        if not self.ready:
            return None
        current = self._extrapolate(self._t, self._filter.x, t)
        blend = self.config.blend_periods * self.config.input_period
        if now is None or blend <= 0 or self._previous is None:
            return current
        alpha = min(max((now - self._t) / blend, 0.0), 1.0)
        if alpha >= 1.0:
            return current
        return alpha * current + (1.0 - alpha) * self._extrapolate(*self._previous, t)

    def velocity(self) -> np.ndarray | None:
        if self._t is None:
            return None
        return self._filter.x.reshape(self.num_joints, self.config.order)[:, 1].copy()
