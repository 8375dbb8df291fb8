"""One refit of the minimum-stretch spline (spec §1.6) for given knot intervals, all joints at once.

Per joint: minimise ``mu |S - Q|^2_W + (1 - mu) T_ref^3 m^T A m`` with C1 continuity, start/end velocity and a
hard start. ``M = A + lambda C P C`` is solved once for ``[C Q + D | e_0 | e_N]`` (joints as columns); the
acceleration conditions are then met by a rank-2 correction through ``X = A^-1 C P C Y``. Arrays are
knot-major, ``(N+1, J)``. Time scaling refits one plan several times, so the work arrays (``SplineWork``)
are allocated once per plan and passed in.
"""

from __future__ import annotations

import numpy as np

from uttg_collect.trajectory.compiled.banded import solve_pentadiagonal, solve_tridiagonal
from uttg_collect.trajectory.compiled.jit import kernel
from uttg_collect.trajectory.compiled.status import (
    A_NOT_POSITIVE_DEFINITE,
    DEGENERATE_ACCELERATION_CONDITIONS,
    M_NOT_POSITIVE_DEFINITE,
    OK,
)
from uttg_collect.trajectory.types import FloatArray

# Rows of the per-knot work array ``rows`` (8, N+1).
_INV_T, _A_DIAG, _A_OFF, _C_DIAG, _M_DIAG, _M_OFF1, _M_OFF2 = 0, 1, 2, 3, 4, 5, 6
_THIRD, _SIXTH = 1.0 / 3.0, 1.0 / 6.0


@kernel
def spline_work(num_knots: int, num_joints: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Work arrays of ``refit`` for plans of ``num_knots`` knots: per-knot rows, the M right-hand side, a
    knot-by-joint scratch array and three knot-by-2 arrays."""
    return (
        np.empty((8, num_knots)),
        np.empty((num_knots, num_joints + 2)),
        np.empty((num_knots, num_joints)),
        np.empty((3, num_knots, 2)),
    )


@kernel
def apply_c(inv_t: FloatArray, x: FloatArray, out: FloatArray) -> None:
    """``out = C x`` for ``x`` ``(N+1, R)``: ``(x_{k+1} - x_k)/T_k - (x_k - x_{k-1})/T_{k-1}``."""
    n1, cols = x.shape
    for c in range(cols):
        out[0, c] = 0.0
    for k in range(n1 - 1):
        inv = inv_t[k]
        for c in range(cols):
            slope = (x[k + 1, c] - x[k, c]) * inv
            out[k, c] += slope
            out[k + 1, c] = -slope


@kernel
def refit(
    intervals: FloatArray,
    data: FloatArray,
    p: FloatArray,
    lam: float,
    mu: float,
    v0: FloatArray,
    a0: FloatArray,
    v_end: FloatArray,
    a_end: FloatArray,
    constrain_acceleration: bool,
    values: FloatArray,
    accelerations: FloatArray,
    rows: FloatArray,
    rhs: FloatArray,
    scratch: FloatArray,
    pairs: FloatArray,
) -> int:
    """Fill ``values`` (S) and ``accelerations`` (m), ``(N+1, J)``, for piece durations ``intervals``.

    ``data`` ``(N+1, J)`` holds Q (row 0 = start), ``p`` ``(N+1,)`` = 1/w (0 = hard); the last four are
    ``spline_work``'s arrays. Returns ``OK`` or a failure code of :mod:`.status`."""
    n1, joints = data.shape
    n = n1 - 1
    inv_t, a_diag, a_off, c_diag = rows[_INV_T], rows[_A_DIAG], rows[_A_OFF, :n], rows[_C_DIAG]
    diag, off1, off2 = rows[_M_DIAG], rows[_M_OFF1, :n], rows[_M_OFF2, : n - 1]
    a_diag[0] = 0.0
    c_diag[0] = 0.0
    for k in range(n):
        t = intervals[k]
        inv = 1.0 / t
        inv_t[k] = inv
        a_off[k] = t * _SIXTH
        a_diag[k] += t * _THIRD
        a_diag[k + 1] = t * _THIRD
        c_diag[k] -= inv
        c_diag[k + 1] = -inv
    for k in range(n1):  # M = A + lambda C P C
        cpc = c_diag[k] * c_diag[k] * p[k]
        if k >= 1:
            cpc += inv_t[k - 1] * inv_t[k - 1] * p[k - 1]
        if k < n:
            inv = inv_t[k]
            cpc += inv * inv * p[k + 1]
            off1[k] = a_off[k] + lam * inv * (c_diag[k] * p[k] + c_diag[k + 1] * p[k + 1])
            if k < n - 1:
                off2[k] = lam * inv * p[k + 1] * inv_t[k + 1]
        diag[k] = a_diag[k] + lam * cpc

    apply_c(inv_t, data, scratch)
    for k in range(n1):
        for j in range(joints):
            rhs[k, j] = scratch[k, j]
        rhs[k, joints] = 0.0
        rhs[k, joints + 1] = 0.0
    for j in range(joints):
        rhs[0, j] -= v0[j]
        rhs[n, j] += v_end[j]
    rhs[0, joints] = 1.0
    rhs[n, joints + 1] = 1.0
    if not solve_pentadiagonal(diag, off1, off2, rhs):
        return M_NOT_POSITIVE_DEFINITE
    # rhs now holds [m_free | Y]; scratch becomes w = lambda m_free + Y H, whose P C w is subtracted from Q
    w = scratch
    if constrain_acceleration:
        y, cy, x = pairs[0], pairs[1], pairs[2]
        for k in range(n1):
            y[k, 0] = rhs[k, joints]
            y[k, 1] = rhs[k, joints + 1]
        apply_c(inv_t, y, cy)
        for k in range(n1):
            cy[k, 0] *= p[k]
            cy[k, 1] *= p[k]
        apply_c(inv_t, cy, x)  # C P C Y
        if not solve_tridiagonal(a_diag, a_off, x):
            return A_NOT_POSITIVE_DEFINITE
        # H = (E X)^-1 (E m_free - e): the rank-2 correction that meets the acceleration conditions
        x00, x01, x10, x11 = x[0, 0], x[0, 1], x[n, 0], x[n, 1]
        det = x00 * x11 - x01 * x10
        if not abs(det) > 1e-300 * mu * mu:
            return DEGENERATE_ACCELERATION_CONDITIONS
        h0 = np.empty(joints)
        h1 = np.empty(joints)
        for j in range(joints):
            r0 = rhs[0, j] - a0[j]
            r1 = rhs[n, j] - a_end[j]
            h0[j] = (x11 * r0 - x01 * r1) / det
            h1[j] = (x00 * r1 - x10 * r0) / det
        for k in range(n1):
            xk0, xk1, yk0, yk1 = x[k, 0], x[k, 1], y[k, 0], y[k, 1]
            for j in range(joints):
                m_free = rhs[k, j]
                accelerations[k, j] = m_free - (xk0 * h0[j] + xk1 * h1[j])
                w[k, j] = yk0 * h0[j] + yk1 * h1[j] + lam * m_free
    else:
        for k in range(n1):
            for j in range(joints):
                accelerations[k, j] = rhs[k, j]
                w[k, j] = lam * rhs[k, j]
    # S = Q - P C w, C w row by row: (w_{k+1} - w_k)/T_k - (w_k - w_{k-1})/T_{k-1}
    slope = np.empty(joints)  # the previous piece's slope, per joint
    for j in range(joints):
        slope[j] = (w[1, j] - w[0, j]) * inv_t[0]
        values[0, j] = data[0, j] - p[0] * slope[j]
    for k in range(1, n):
        pk, inv = p[k], inv_t[k]
        for j in range(joints):
            ahead = (w[k + 1, j] - w[k, j]) * inv
            values[k, j] = data[k, j] - pk * (ahead - slope[j])
            slope[j] = ahead
    for j in range(joints):
        values[n, j] = data[n, j] + p[n] * slope[j]
    return OK
