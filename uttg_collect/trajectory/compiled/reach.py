"""How far each joint can get by a given time from its current velocity, at its velocity and acceleration
limits (rapid mode pulls knot targets beyond that back into reach)."""

from __future__ import annotations

import numpy as np

from uttg_collect.trajectory.compiled.jit import kernel
from uttg_collect.trajectory.types import FloatArray


@kernel
def _reach(v0: float, velocity: float, acceleration: float, tau: float) -> float:
    """Displacement reachable in ``tau`` accelerating from ``v0`` up to the velocity limit (inf: unlimited)."""
    v0 = min(v0, velocity)
    t_acc = max((velocity - v0) / acceleration, 0.0)
    t_a = min(tau, t_acc)
    d = v0 * t_a + 0.5 * acceleration * t_a * t_a + velocity * (tau - t_a)
    return d if np.isfinite(d) else np.inf


@kernel
def within_reach(
    q: FloatArray,
    qd: FloatArray,
    horizon: FloatArray,
    targets: FloatArray,
    fraction: float,
    velocity: FloatArray,
    acceleration: FloatArray,
) -> FloatArray:
    """``targets`` ``(K, J)`` clamped to ``fraction`` of the displacement reachable by each knot's time
    ``horizon`` ``(K,)`` (after now), per direction."""
    out = np.empty_like(targets)
    for k in range(targets.shape[0]):
        tau = horizon[k]
        for j in range(targets.shape[1]):
            up = q[j] + fraction * _reach(qd[j], velocity[j], acceleration[j], tau)
            down = q[j] - fraction * _reach(-qd[j], velocity[j], acceleration[j], tau)
            out[k, j] = min(max(targets[k, j], down), up)
    return out
