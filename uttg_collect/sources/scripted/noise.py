"""Human-like imperfection for the virtual operator: slow drift, tremor, irregular timing, varying pace.

Why: a scripted operator that streams perfect targets at a perfect rate would make every method look the
same. Human teleoperation streams wander by millimetres (slow, correlated drift), shake a little (tremor),
arrive at irregular instants and vary in speed from one attempt to the next. Each effect is one parameter;
all zero gives the ideal operator. Every draw comes from one seeded generator, so an episode is reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class NoiseConfig:
    """Operator noise; zero everywhere = an ideal operator."""

    #: standard deviation of the slow position drift (Ornstein-Uhlenbeck) per axis [mm]
    drift_mm: float = 2.0
    #: correlation time of the drift [s]
    drift_tau_s: float = 0.4
    #: white position noise per sample (tremor, tracking noise) [mm]
    tremor_mm: float = 0.3
    #: standard deviation of the slow orientation drift per axis [deg]
    rotation_deg: float = 1.0
    #: uniform jitter of each sample's time stamp around the nominal input period [ms]
    timing_jitter_ms: float = 3.0
    #: each phase of the script takes (1 +- this) times its nominal duration
    pace_jitter: float = 0.15

    def __post_init__(self) -> None:
        for name in ("drift_mm", "tremor_mm", "rotation_deg", "timing_jitter_ms", "pace_jitter"):
            if getattr(self, name) < 0:
                raise ValueError(f"noise.{name} must be >= 0, got {getattr(self, name)}")
        if self.drift_tau_s <= 0:
            raise ValueError(f"noise.drift_tau_s must be > 0, got {self.drift_tau_s}")
        if self.pace_jitter >= 0.9:
            raise ValueError(f"noise.pace_jitter must be < 0.9, got {self.pace_jitter}")


class HumanNoise:
    """Per-end-effector drift state; ``perturb(t, poses)`` returns noisy copies of the poses."""

    def __init__(self, config: NoiseConfig, num_end_effectors: int, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng
        self._n = num_end_effectors
        self._drift: np.ndarray = np.zeros((num_end_effectors, 3))
        self._rot_drift: np.ndarray = np.zeros((num_end_effectors, 3))
        self._last_t: float | None = None
        if config.drift_mm > 0:
            self._drift = rng.normal(0.0, config.drift_mm * 1e-3, (num_end_effectors, 3))
        if config.rotation_deg > 0:
            self._rot_drift = rng.normal(0.0, np.radians(config.rotation_deg), (num_end_effectors, 3))

    def pace(self) -> float:
        """Duration factor of the next phase."""
        j = self.config.pace_jitter
        return float(self.rng.uniform(1.0 - j, 1.0 + j)) if j > 0 else 1.0

    def stamp_jitter(self) -> float:
        """Offset [s] of the next sample's time stamp from the nominal grid."""
        j = self.config.timing_jitter_ms * 1e-3
        return float(self.rng.uniform(-j, j)) if j > 0 else 0.0

    def _advance(self, t: float) -> None:
        dt = 0.0 if self._last_t is None else max(0.0, t - self._last_t)
        self._last_t = t
        if dt == 0.0:
            return
        decay = np.exp(-dt / self.config.drift_tau_s)
        spread = np.sqrt(1.0 - decay**2)
        if self.config.drift_mm > 0:
            sigma = self.config.drift_mm * 1e-3
            self._drift = decay * self._drift + spread * self.rng.normal(0.0, sigma, self._drift.shape)
        if self.config.rotation_deg > 0:
            sigma = np.radians(self.config.rotation_deg)
            self._rot_drift = decay * self._rot_drift + spread * self.rng.normal(0.0, sigma, self._rot_drift.shape)

    def perturb(self, t: float, poses: np.ndarray) -> np.ndarray:
        """Noisy copies of ``poses`` ``(E, 4, 4)`` at time ``t`` (non-decreasing across calls)."""
        self._advance(t)
        out = np.array(poses, dtype=float)
        offset = self._drift.copy()
        if self.config.tremor_mm > 0:
            offset += self.rng.normal(0.0, self.config.tremor_mm * 1e-3, offset.shape)
        out[:, :3, 3] += offset
        if self.config.rotation_deg > 0:
            for k in range(self._n):
                out[k, :3, :3] = rotation_from_vector(self._rot_drift[k]) @ out[k, :3, :3]
        return out


def rotation_from_vector(w: np.ndarray) -> np.ndarray:
    """Rotation matrix of the rotation vector ``w`` (Rodrigues)."""
    angle = float(np.linalg.norm(w))
    if angle < 1e-12:
        return np.eye(3)
    k = np.asarray(w, dtype=float) / angle
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * kx + (1.0 - np.cos(angle)) * (kx @ kx)
