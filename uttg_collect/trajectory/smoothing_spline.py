"""The minimum-stretch (smoothing) cubic spline of one UTTG plan, solved with banded factorizations.

Per joint we minimise ``mu * |S - Q|^2_W + (1 - mu) * T_ref^3 * m^T A m`` over knot values ``S`` and knot
accelerations ``m``, subject to C1 continuity with start velocity ``v0`` and end velocity ``vN``, a hard start
position (``p_0 = 0``), and start/end accelerations ``a0``/``aN`` (spec §1.6). All joints share the knots, so
the two factorizations (tridiagonal ``A`` and pentadiagonal ``M = A + lambda C P C``) are computed once and
every joint is a column of one multiple-right-hand-side solve. ``lambda`` is normalized by ``T_ref`` (§1.4):
in plain seconds, ``mu = 0.5`` would freeze the output.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack


class SplineError(ValueError):
    """A plan that cannot be solved (too few pieces, non-positive intervals, bad weights)."""


@dataclass(frozen=True)
class SplineSolution:
    """Knot times relative to the plan start ``(N+1,)``, knot values ``S`` and accelerations ``m`` ``(N+1, J)``."""

    times: np.ndarray
    values: np.ndarray
    accelerations: np.ndarray


def smoothing_lambda(mu: float, t_ref: float) -> float:
    """``lambda = (1 - mu) / mu * T_ref^3`` (spec §1.4)."""
    if not 0.0 < mu <= 1.0:
        raise SplineError(f"mu must be in (0, 1], got {mu}")
    if not t_ref > 0.0:
        raise SplineError(f"T_ref must be > 0 s, got {t_ref}")
    return (1.0 - mu) / mu * t_ref**3


def _banded_cholesky(band: np.ndarray, name: str) -> np.ndarray:
    """LAPACK ``pbtrf`` on upper banded storage (scipy's ``cholesky_banded`` minus its per-call checks)."""
    factor, info = lapack.dpbtrf(band)
    if info != 0:
        raise SplineError(f"{name} is not positive definite (LAPACK info {info}); check intervals and weights")
    return factor


def _banded_solve(factor: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    solution, info = lapack.dpbtrs(factor, rhs)
    if info != 0:
        raise SplineError(f"banded solve failed (LAPACK info {info})")
    return solution


def _tridiagonal_product(diag: np.ndarray, off: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``T @ x`` for a symmetric tridiagonal ``T`` given by its diagonal and first off-diagonal."""
    out = diag[:, None] * x
    out[:-1] += off[:, None] * x[1:]
    out[1:] += off[:, None] * x[:-1]
    return out


def _spline_matrices(intervals: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Diagonals of ``A`` (Gram) and ``C`` (second differences), spec §1.2."""
    n = intervals.shape[0]
    a_diag = np.empty(n + 1)
    a_diag[0] = intervals[0] / 3.0
    a_diag[-1] = intervals[-1] / 3.0
    a_diag[1:-1] = (intervals[:-1] + intervals[1:]) / 3.0
    a_off = intervals / 6.0
    inv = 1.0 / intervals
    c_diag = np.empty(n + 1)
    c_diag[0] = -inv[0]
    c_diag[-1] = -inv[-1]
    c_diag[1:-1] = -(inv[:-1] + inv[1:])
    return a_diag, a_off, c_diag, inv


def solve_smoothing_spline(
    intervals: np.ndarray,
    data: np.ndarray,
    weights_inv: np.ndarray,
    mu: float,
    t_ref: float,
    v0: np.ndarray,
    a0: np.ndarray,
    v_end: np.ndarray | None = None,
    a_end: np.ndarray | None = None,
    constrain_acceleration: bool = True,
) -> SplineSolution:
    """Solve one plan.

    intervals: ``(N,)`` piece durations ``T_k > 0``; data: ``(N+1, J)`` rows ``Q`` (row 0 = start position);
    weights_inv: ``(N+1,)`` ``p_k = 1/w_k`` (``p_0 = 0`` for a hard start, larger = looser point);
    v0, a0: ``(J,)`` start velocity/acceleration; v_end, a_end: end state (default rest).
    ``constrain_acceleration=False`` drops the acceleration conditions (the C1-only form of spec §1.5).
    """
    intervals = np.asarray(intervals, dtype=float)
    data = np.asarray(data, dtype=float)
    p = np.asarray(weights_inv, dtype=float)
    n = intervals.shape[0]
    if n < 2:
        raise SplineError(f"a plan needs at least 2 pieces, got {n}; insert intermediate points")
    if data.ndim != 2 or data.shape[0] != n + 1:
        raise SplineError(f"data has shape {data.shape}, expected ({n + 1}, J) for {n} pieces")
    if p.shape != (n + 1,) or np.any(p < 0):
        raise SplineError("weights_inv must be (N+1,) and >= 0")
    if not np.all(intervals > 0):
        raise SplineError(f"piece durations must be > 0, got min {intervals.min()}")
    num_joints = data.shape[1]
    zeros = np.zeros(num_joints)
    v_end = zeros if v_end is None else v_end
    a_end = zeros if a_end is None else a_end
    lam = smoothing_lambda(mu, t_ref)

    a_diag, a_off, c_diag, c_off = _spline_matrices(intervals)

    # M = A + lambda * C P C, pentadiagonal; banded upper storage for cholesky_banded (u = 2).
    cpc_0 = c_diag**2 * p
    cpc_0[1:] += c_off**2 * p[:-1]
    cpc_0[:-1] += c_off**2 * p[1:]
    cpc_1 = c_off * (c_diag[:-1] * p[:-1] + c_diag[1:] * p[1:])
    cpc_2 = c_off[:-1] * p[1:-1] * c_off[1:]
    m_band = np.zeros((3, n + 1))
    m_band[2] = a_diag + lam * cpc_0
    m_band[1, 1:] = a_off + lam * cpc_1
    m_band[0, 2:] = lam * cpc_2
    a_band = np.zeros((2, n + 1))
    a_band[1] = a_diag
    a_band[0, 1:] = a_off
    m_chol = _banded_cholesky(m_band, "M = A + lambda C P C")
    a_chol = _banded_cholesky(a_band, "A")

    # One M-solve for [R | E^T], one A-solve for [E^T | C P C Y].
    rhs = np.zeros((n + 1, num_joints + 2))
    rhs[:, :num_joints] = _tridiagonal_product(c_diag, c_off, data)
    rhs[0, :num_joints] -= v0
    rhs[-1, :num_joints] += v_end
    rhs[0, num_joints] = 1.0
    rhs[-1, num_joints + 1] = 1.0
    sol_m = _banded_solve(m_chol, rhs)
    m_free, y = sol_m[:, :num_joints], sol_m[:, num_joints:]

    rhs_a = np.zeros((n + 1, 4))
    rhs_a[0, 0] = 1.0
    rhs_a[-1, 1] = 1.0
    rhs_a[:, 2:] = _tridiagonal_product(c_diag, c_off, p[:, None] * _tridiagonal_product(c_diag, c_off, y))
    sol_a = _banded_solve(a_chol, rhs_a)
    z, x = sol_a[:, :2], sol_a[:, 2:]

    times = np.concatenate([[0.0], np.cumsum(intervals)])
    if not constrain_acceleration:
        values = data - lam * p[:, None] * _tridiagonal_product(c_diag, c_off, m_free)
        return SplineSolution(times=times, values=values, accelerations=m_free)

    inv_mu = 1.0 / mu
    k_mat = inv_mu * x[[0, -1]]  # E X
    residual = m_free[[0, -1]] - np.vstack([a0, a_end])
    det = k_mat[0, 0] * k_mat[1, 1] - k_mat[0, 1] * k_mat[1, 0]
    if not abs(det) > 1e-300:
        raise SplineError("the acceleration conditions are degenerate for these intervals; add pieces")
    kappa = np.array([k_mat[1, 1] * residual[0] - k_mat[0, 1] * residual[1],
                      k_mat[0, 0] * residual[1] - k_mat[1, 0] * residual[0]]) / det
    accelerations = m_free - inv_mu * (x @ kappa)
    pc_m = p[:, None] * _tridiagonal_product(c_diag, c_off, accelerations)
    pc_z = p[:, None] * _tridiagonal_product(c_diag, c_off, z)
    values = data - lam * pc_m - inv_mu * (pc_z @ kappa)
    return SplineSolution(times=times, values=values, accelerations=accelerations)
