"""Kalman-filter motion predictor for operator input (spec §6), built on filterpy.

One filter per joint, identical in structure and independent: every joint has the same model (``F``, ``Q``,
``H``, ``R``, initial ``P``) and is measured at every sample, so all joints share one covariance and one gain.
A filterpy ``KalmanFilter`` of one joint's model carries that covariance recursion; the joints' states are
one ``(J, order)`` array advanced with its ``F`` and corrected with its gain ``K``. This is exactly the
block-diagonal stacked filter (checked to 1e-15), at the cost of an ``order``-sized filter per sample
instead of a ``J·order``-sized one: the predictor runs inside the re-plan tick of every actuator group.
Constant-velocity (white-acceleration) or constant-acceleration (white-jerk) model.

Time steps
----------
Each step uses the true interval between the samples' own time stamps, ``dt = t_k - t_{k-1}``, in both the
transition ``F(dt)`` and the discretized process noise ``Q(dt)`` of the continuous white-noise model
(``Q`` is O(dt) in its last diagonal entry and O(dt^3) (CV) / O(dt^5) (CA) in position, so the uncertainty
the model adds between two samples grows with the time between them, as it must).

There is no lower clamp on ``dt``. As ``dt -> 0``, ``F -> I`` and ``Q -> 0``: two near-simultaneous samples
are two measurements of (almost) the same state, and two sequential Kalman updates of one state with
independent noise ``R`` are *exactly* one update with their mean and the combined noise ``R / 2`` — the
principled way to merge them, which the filter therefore does by itself (``dt = 0`` is that limit exactly).
A short baseline then carries little velocity information and the filter weighs it accordingly. The
clamp this replaces (``dt >= 0.2`` input periods) stretched a 0.7 ms gap to 6.7 ms while the measured
displacement stayed a 0.7 ms one, so every burst read as "almost stopped": a 1.0 rad/s ramp with pairs of
stamps 0.7 ms apart was estimated at 0.03 rad/s.

A gap longer than ``gap_periods`` input periods resets the filter (counted in ``resets``): the old velocity
says nothing about the operator after a pause. Stamps must not decrease (the follower drops out-of-order
input before it reaches the predictor).

Blend
-----
With ``blend_periods > 0`` the prediction cross-fades, as ``now`` advances past the newest stamp, from the
prediction as it stood at that stamp to the new posterior's, so the predicted path is continuous in
``now`` across updates instead of jumping by the innovation. "As it stood" includes a cross-fade still in
progress (samples closer than the blend time), so continuity holds for any blend length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter

from uttg_collect.trajectory.types import FloatArray


@dataclass(frozen=True)
class PredictorConfig:
    input_period: float = 1.0 / 30.0  # nominal T_in [s]
    model: str = "cv"  # "cv" (constant velocity) or "ca" (constant acceleration)
    measurement_std: float = 0.002  # sigma_z [rad]: input noise (encoder ticks, hand-tracking jitter)
    process_noise: float = 5.0  # q_c: spectral density of the white acceleration [rad^2/s^3] (jerk for "ca")
    initial_velocity_std: float = 1.0  # [rad/s]
    initial_acceleration_std: float = 10.0  # [rad/s^2], "ca" only
    min_samples: int = 3  # predictions start after this many samples
    # Cross-fade from the previous sample's prediction to the new one over this many input periods, so
    # the predicted path moves continuously instead of jumping by the innovation at every sample (0 = off).
    blend_periods: float = 0.0
    gap_periods: float = 5.0  # a gap between stamps longer than this many input periods resets the filter

    def __post_init__(self) -> None:
        if self.model not in ("cv", "ca"):
            raise ValueError(f"predictor model must be 'cv' or 'ca', got {self.model!r}")
        positive = {
            "input_period": self.input_period,
            "measurement_std": self.measurement_std,
            "process_noise": self.process_noise,
            "initial_velocity_std": self.initial_velocity_std,
            "initial_acceleration_std": self.initial_acceleration_std,
            "gap_periods": self.gap_periods,
        }
        bad = [k for k, v in positive.items() if not (math.isfinite(v) and v > 0)]
        if bad:
            raise ValueError(f"predictor {', '.join(bad)} must be finite and > 0")
        if not (math.isfinite(self.blend_periods) and self.blend_periods >= 0):
            raise ValueError(f"predictor blend_periods must be finite and >= 0, got {self.blend_periods!r}")
        if isinstance(self.min_samples, bool) or int(self.min_samples) != self.min_samples or self.min_samples < 1:
            raise ValueError(f"predictor min_samples must be an integer >= 1, got {self.min_samples!r}")

    @property
    def order(self) -> int:
        return 2 if self.model == "cv" else 3


def _transition(dt: float, order: int) -> FloatArray:
    if order == 2:
        return np.array([[1.0, dt], [0.0, 1.0]])
    return np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])


def _advanced(states: FloatArray, dt: float) -> FloatArray:
    """``states @ F(dt).T`` for ``(J, order)`` joint states, written out joint by joint: a matrix product may
    round differently for another number of rows, and a joint's numbers must not depend on how many joints
    share the array (actuator groups share one predictor over the whole vector)."""
    out = states.copy()
    if states.shape[1] == 2:
        out[:, 0] = states[:, 0] + dt * states[:, 1]
    else:
        out[:, 0] = states[:, 0] + dt * states[:, 1] + (0.5 * dt * dt) * states[:, 2]
        out[:, 1] = states[:, 1] + dt * states[:, 2]
    return out


def _process_noise(dt: float, order: int, q_c: float) -> FloatArray:
    """Discretized continuous white-noise model (white acceleration for CV, white jerk for CA)."""
    if order == 2:
        return q_c * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    return q_c * np.array(
        [[dt**5 / 20, dt**4 / 8, dt**3 / 6], [dt**4 / 8, dt**3 / 3, dt**2 / 2], [dt**3 / 6, dt**2 / 2, dt]]
    )


class KalmanPredictor:
    """``update(t, q)`` per input sample; ``predict(t)`` gives the expected input at absolute time ``t``.

    ``resets`` counts the resets caused by gaps (not the explicit ``reset()`` of a new episode).
    """

    def __init__(self, num_joints: int, config: PredictorConfig | None = None) -> None:
        self.config = config or PredictorConfig()
        self.num_joints = num_joints
        order = self.config.order
        # one joint's filter: its covariance and gain are every joint's (see the module docstring)
        self._filter = KalmanFilter(dim_x=order, dim_z=1)
        self._filter.H = np.eye(1, order)
        self._filter.R = np.array([[self.config.measurement_std**2]])
        self._state = np.zeros((num_joints * order, 1))  # joint-major: [q_0, v_0, (a_0), q_1, ...]
        self._no_innovation = np.zeros((1, 1))
        self.resets = 0
        self.reset()

    def resized(self, num_joints: int) -> KalmanPredictor:
        """A fresh predictor of this model for ``num_joints`` joints (one stage shared by actuator groups)."""
        return KalmanPredictor(num_joints, self.config)

    def reset(self) -> None:
        self._t: float | None = None
        # the prediction as it stood when the newest sample came in: (stamp, state at that stamp)
        self._previous: tuple[float, FloatArray] | None = None
        self._samples = 0

    @property
    def ready(self) -> bool:
        return self._samples >= self.config.min_samples

    @property
    def last_stamp(self) -> float | None:
        return self._t

    def _shift(self, x: FloatArray, dt: float) -> FloatArray:
        """The state's polynomial re-expressed ``dt`` later (exact: a polynomial's Taylor shift), joint by joint."""
        return _advanced(x.reshape(self.num_joints, self.config.order), dt).reshape(-1, 1)

    def update(self, t: float, q: FloatArray) -> None:
        cfg = self.config
        order = cfg.order
        t = float(t)
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.shape != (self.num_joints,) or not np.all(np.isfinite(q)) or not math.isfinite(t):
            raise ValueError(f"predictor sample must be finite with {self.num_joints} joints")
        if self._t is not None and t < self._t:
            raise ValueError(f"predictor stamps must not decrease: {t!r} after {self._t!r}")
        if self._t is not None and t - self._t > cfg.gap_periods * cfg.input_period:
            self.reset()
            self.resets += 1
        if self._t is None:
            self._previous = None
            x = np.zeros((self.num_joints, order))
            x[:, 0] = q
            self._state = x.reshape(-1, 1)
            self._filter.x = np.zeros((order, 1))
            self._filter.P = np.diag(
                [cfg.measurement_std**2, cfg.initial_velocity_std**2, cfg.initial_acceleration_std**2][:order]
            )
        else:
            dt = t - self._t
            self._previous = (t, self._blended_state(t, self._t))
            transition = _transition(dt, order)
            # the shared covariance: prior, gain, posterior (the filter's own state stays zero: no innovation)
            self._filter.predict(F=transition, Q=_process_noise(dt, order, cfg.process_noise))
            self._filter.update(self._no_innovation)
            states = _advanced(self._state.reshape(self.num_joints, order), dt)
            states += (q - states[:, 0])[:, None] * self._filter.K[:, 0]
            self._state = states.reshape(-1, 1)
        self._t = t
        self._samples += 1

    def _alpha(self, now: float | None) -> float:
        """Weight of the newest posterior in the blend at time ``now`` (1 = no blend)."""
        blend = self.config.blend_periods * self.config.input_period
        if now is None or blend <= 0 or self._previous is None or self._t is None:
            return 1.0
        return min(max((now - self._t) / blend, 0.0), 1.0)

    def _blended_state(self, at: float, newest: float) -> FloatArray:
        """The state whose extrapolation is the (blended) prediction as of ``now = at``, expressed at ``at``
        (``newest``: the stamp of the newest sample, ``self._t``)."""
        current = self._shift(self._state, at - newest)
        alpha = self._alpha(at)
        if alpha >= 1.0 or self._previous is None:  # alpha < 1 only with a previous prediction
            return current
        stamp, x = self._previous
        return alpha * current + (1.0 - alpha) * self._shift(x, at - stamp)

    def _extrapolate(self, stamp: float, x: FloatArray, t: float) -> FloatArray:
        h = max(float(t) - stamp, 0.0)
        state = x.reshape(self.num_joints, self.config.order)
        out = state[:, 0] + h * state[:, 1]
        if self.config.order == 3:
            out = out + 0.5 * h * h * state[:, 2]
        return out

    def predict(self, t: float, now: float | None = None) -> FloatArray | None:
        """Expected input at time ``t`` (extrapolated from the last sample), or None while not ready.

        With ``blend_periods`` > 0 and ``now`` given, the prediction cross-fades from the one that stood
        when the newest sample came in to the current one as ``now`` advances past that sample.
        """
        if not self.ready or self._t is None:  # ready: at least one sample, so a stamp
            return None
        current = self._extrapolate(self._t, self._state, t)
        alpha = self._alpha(now)
        if alpha >= 1.0 or self._previous is None:  # alpha < 1 only with a previous prediction
            return current
        stamp, x = self._previous
        return alpha * current + (1.0 - alpha) * self._extrapolate(stamp, x, t)

    def velocity(self) -> FloatArray | None:
        if self._t is None:
            return None
        velocity: FloatArray = self._state.reshape(self.num_joints, self.config.order)[:, 1].copy()
        return velocity

    def acceleration(self) -> FloatArray | None:
        """Estimated acceleration ("ca" model), or None ("cv" or no sample yet)."""
        if self._t is None or self.config.order != 3:
            return None
        acceleration: FloatArray = self._state.reshape(self.num_joints, 3)[:, 2].copy()
        return acceleration
