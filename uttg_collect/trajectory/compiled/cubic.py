"""Evaluating a running cubic plan at one instant (every output tick does, for every actuator group)."""

from __future__ import annotations

import numpy as np

from uttg_collect.trajectory.compiled.jit import kernel
from uttg_collect.trajectory.types import FloatArray


@kernel
def cubic_state(
    times: FloatArray, values: FloatArray, b: FloatArray, accelerations: FloatArray, jerk: FloatArray, tau: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Position, velocity and acceleration ``(J,)`` at ``tau`` after the plan start: the start state before
    it, rest at the end after it; piece ``k`` is ``s + b x + m x^2/2 + j x^3/6`` on ``[t_k, t_{k+1})``."""
    joints = values.shape[1]
    n = times.shape[0] - 1
    q, qd, qdd = np.empty(joints), np.empty(joints), np.empty(joints)
    if tau <= 0.0:
        for i in range(joints):
            q[i], qd[i], qdd[i] = values[0, i], b[0, i], accelerations[0, i]
        return q, qd, qdd
    if tau >= times[n]:
        for i in range(joints):
            q[i], qd[i], qdd[i] = values[n, i], 0.0, 0.0
        return q, qd, qdd
    k = min(max(int(np.searchsorted(times, tau, side="right")) - 1, 0), n - 1)
    x = tau - times[k]
    for i in range(joints):
        s, v, m, j = values[k, i], b[k, i], accelerations[k, i], jerk[k, i]
        q[i] = s + x * (v + x * (0.5 * m + x * j / 6.0))
        qd[i] = v + x * (m + 0.5 * x * j)
        qdd[i] = m + x * j
    return q, qd, qdd
