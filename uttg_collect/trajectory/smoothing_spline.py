"""The minimum-stretch (smoothing) cubic spline of one UTTG plan.

Per joint we minimise ``mu * |S - Q|^2_W + (1 - mu) * T_ref^3 * m^T A m`` over knot values ``S`` and knot
accelerations ``m``, subject to C1 continuity with start velocity ``v0`` and end velocity ``vN``, a hard start
position (``p_0 = 0``), and start/end accelerations ``a0``/``aN`` (spec §1.6). All joints share the knots, so
both banded factorizations (tridiagonal ``A``, pentadiagonal ``M = A + lambda C P C``) serve every joint; the
solve is the compiled kernel :func:`uttg_collect.trajectory.compiled.spline.refit`. ``lambda`` is normalized by
``T_ref`` (§1.4): in plain seconds, ``mu = 0.5`` would freeze the output.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uttg_collect.errors import UttgError
from uttg_collect.trajectory.compiled import status
from uttg_collect.trajectory.compiled.arrays import c_floats
from uttg_collect.trajectory.compiled.spline import refit, spline_work
from uttg_collect.trajectory.types import FloatArray


class SplineError(UttgError, ValueError):
    """A plan that cannot be solved (too few pieces, non-positive intervals, bad weights)."""


_MESSAGES = {
    status.NON_POSITIVE_INTERVAL: "piece durations must be > 0, got min {detail}",
    status.M_NOT_POSITIVE_DEFINITE: "M = A + lambda C P C is not positive definite; check intervals and weights",
    status.A_NOT_POSITIVE_DEFINITE: "A is not positive definite; check intervals and weights",
    status.DEGENERATE_ACCELERATION_CONDITIONS: "the acceleration conditions are degenerate for these intervals; "
    "add pieces",
    status.NAN_STRETCH: "piece durations must be > 0, got min {detail} (NaN peaks: non-finite data)",
    status.NEGATIVE_WEIGHT: "weights_inv must be (N+1,) and >= 0, got {detail}",
}


def raise_for_status(code: int, detail: float) -> None:
    """Raise the ``SplineError`` a kernel's result code stands for (nothing for ``OK``)."""
    if code != status.OK:
        raise SplineError(_MESSAGES[code].format(detail=detail))


@dataclass(frozen=True)
class SplineSolution:
    """Knot times relative to the plan start ``(N+1,)``, knot values ``S`` and accelerations ``m`` ``(N+1, J)``."""

    times: FloatArray
    values: FloatArray
    accelerations: FloatArray


def smoothing_lambda(mu: float, t_ref: float) -> float:
    """``lambda = (1 - mu) / mu * T_ref^3`` (spec §1.4)."""
    if not 0.0 < mu <= 1.0:
        raise SplineError(f"mu must be in (0, 1], got {mu}")
    if not t_ref > 0.0:
        raise SplineError(f"T_ref must be > 0 s, got {t_ref}")
    return (1.0 - mu) / mu * t_ref**3


def check_plan_shape(intervals: FloatArray, data: FloatArray) -> int:
    """The number of pieces N, after checking there are at least 2 and ``data`` is ``(N+1, J)``."""
    n = intervals.shape[0]
    if n < 2:
        raise SplineError(f"a plan needs at least 2 pieces, got {n}; insert intermediate points")
    if data.ndim != 2 or data.shape[0] != n + 1:
        raise SplineError(f"data has shape {data.shape}, expected ({n + 1}, J) for {n} pieces")
    return n


def solve_smoothing_spline(
    intervals: FloatArray,
    data: FloatArray,
    weights_inv: FloatArray,
    mu: float,
    t_ref: float,
    v0: FloatArray,
    a0: FloatArray,
    v_end: FloatArray | None = None,
    a_end: FloatArray | None = None,
    constrain_acceleration: bool = True,
) -> SplineSolution:
    """Solve one plan.

    intervals: ``(N,)`` piece durations ``T_k > 0``; data: ``(N+1, J)`` rows ``Q`` (row 0 = start position);
    weights_inv: ``(N+1,)`` ``p_k = 1/w_k`` (``p_0 = 0`` for a hard start, larger = looser point);
    v0, a0: ``(J,)`` start velocity/acceleration; v_end, a_end: end state (default rest).
    ``constrain_acceleration=False`` drops the acceleration conditions (the C1-only form of spec §1.5).
    """
    intervals, data = c_floats(intervals), c_floats(data)
    n = check_plan_shape(intervals, data)
    joints = data.shape[1]
    p = c_floats(weights_inv)
    if p.shape != (n + 1,):
        raise SplineError(f"weights_inv must be (N+1,) = ({n + 1},), got shape {p.shape}")
    if np.any(p < 0):
        raise_for_status(status.NEGATIVE_WEIGHT, float(p.min()))
    if not intervals.min() > 0.0:
        raise_for_status(status.NON_POSITIVE_INTERVAL, float(intervals.min()))
    zeros = np.zeros(joints)

    def state(x: FloatArray | None) -> FloatArray:
        return zeros if x is None else c_floats(np.broadcast_to(np.asarray(x, dtype=float), (joints,)))

    values, accelerations = np.empty((n + 1, joints)), np.empty((n + 1, joints))
    lam = smoothing_lambda(mu, t_ref)
    code = refit(
        intervals, data, p, lam, float(mu), state(v0), state(a0), state(v_end), state(a_end),
        constrain_acceleration, values, accelerations, *spline_work(n + 1, joints),
    )  # fmt: skip
    raise_for_status(code, 0.0)
    return SplineSolution(
        times=np.concatenate([[0.0], np.cumsum(intervals)]), values=values, accelerations=accelerations
    )
