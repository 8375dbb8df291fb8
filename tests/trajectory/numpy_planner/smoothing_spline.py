"""The minimum-stretch (smoothing) cubic spline of one UTTG plan, solved with banded factorizations.

Per joint we minimise ``mu * |S - Q|^2_W + (1 - mu) * T_ref^3 * m^T A m`` over knot values ``S`` and knot
accelerations ``m``, subject to C1 continuity with start velocity ``v0`` and end velocity ``vN``, a hard start
position (``p_0 = 0``), and start/end accelerations ``a0``/``aN`` (spec §1.6). All joints share the knots, so
the two factorizations (tridiagonal ``A`` and pentadiagonal ``M = A + lambda C P C``) are computed once and
every joint is a column of one multiple-right-hand-side solve. ``lambda`` is normalized by ``T_ref`` (§1.4):
in plain seconds, ``mu = 0.5`` would freeze the output.

Time scaling (§3) refits the same data with stretched intervals several times per plan, within a re-plan
budget of 1 ms, and at this size the fixed cost of each numpy call (~1 us), not arithmetic, dominates.
So ``SplineSolver`` keeps work arrays per plan shape (reused across plans), prepares everything that does
not depend on the intervals once per plan, and makes each refit a short fixed sequence of in-place,
contiguous numpy operations plus two LAPACK calls (``dpbsv`` for ``M``, ``dptsv`` for the tridiagonal
``A``). Arrays are joint-major, ``(J, N+1)``: that is LAPACK's column-major layout of the ``(N+1, J)``
right-hand sides (no copies), and it makes reductions over joints row-wise.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.linalg import lapack

from uttg_collect.errors import UttgError
from uttg_collect.trajectory.types import FloatArray


class SplineError(UttgError, ValueError):
    """A plan that cannot be solved (too few pieces, non-positive intervals, bad weights)."""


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


@lru_cache(maxsize=32)
def _constant_weights(n1: int) -> FloatArray:
    """The p-independent part of ``SplineSolver``'s coefficient weights (read-only, shared)."""
    weights = np.zeros((6, 3, 2, n1))
    weights[2, 0] = 1.0 / 3.0  # (T_{k-1} + T_k) / 3 on the diagonal of M
    weights[1, 0, 0] = 1.0 / 6.0  # T_{k-1} / 6 on its first off-diagonal
    weights[SplineSolver._A_DIAG, 0] = 1.0 / 3.0
    weights[SplineSolver._SIXTH, 0, 1] = 1.0 / 6.0
    weights[SplineSolver._HALF, 0, 1] = 0.5
    weights.setflags(write=False)
    return weights


class SplineSolver:
    """The spline of one plan (fixed data, weights, ``mu`` and boundary state) for any knot intervals.

    Work arrays depend only on the plan's shape, so one solver serves every plan of that shape:
    ``load(...)`` sets a plan, ``solve(intervals)`` refits it in place. Afterwards ``values_by_joint`` and
    ``accelerations_by_joint`` (``(J, N+1)``, C-contiguous views of one ``(2, J, N+1)`` array ``stacked``,
    overwritten by the next ``solve``) hold ``S`` and ``m``; ``intervals`` the piece durations; and ``inv_row``, ``sixth_row``,
    ``half_row`` (``(N+1,)``) hold ``1/T_k``, ``T_k/6``, ``T_k/2`` per piece with a trailing 0, the shape
    the joint-major piece arrays of time scaling broadcast against. ``solution()`` copies the refit out.
    ``constrain_acceleration=False`` drops the acceleration conditions (the C1-only form of spec §1.5).
    """

    # Rows of the per-refit coefficient array: the upper band of M (3 rows), the diagonal of A, T_k/6 (the
    # off-diagonal of A, plus a trailing 0) and T_k/2.
    _BAND, _A_DIAG, _SIXTH, _HALF = slice(0, 3), 3, 4, 5

    def __init__(self, num_pieces: int, num_joints: int, constrain_acceleration: bool = True) -> None:
        """Work arrays for plans of ``num_pieces`` pieces and ``num_joints`` joints; ``load`` a plan next."""
        if num_pieces < 2:
            raise SplineError(f"a plan needs at least 2 pieces, got {num_pieces}; insert intermediate points")
        n, n1 = num_pieces, num_pieces + 1
        self.num_pieces, self.num_joints = n, num_joints
        self.constrain_acceleration = constrain_acceleration
        self._p = np.empty(n1)
        self._boundary_acc = np.zeros((num_joints, 2))
        self._d = np.zeros((num_joints, n1))  # D of spec §1.2 (joint-major): -v0 at knot 0, +vN at knot N

        # Per-knot features of the knot spacing, padded with a zero before knot 0 and after knot N:
        # T_{k-1}, 1/T_{k-1}^2 and 1/(T_{k-2} T_{k-1}) at index k. Every entry of A and of
        # lambda C P C (spec §1.2) is a p-weighted sum of these at knots k and k+1:
        #   M diagonal   (T_{k-1} + T_k)/3 + u_k^2 (p_{k-1} + p_k) + v_k^2 (p_k + p_{k+1}) + 2 p_k u_k v_k
        #   M first off  T_{k-1}/6 - u_k^2 (p_{k-1} + p_k) - p_{k-1} u_{k-1} v_{k-1} - p_k u_k v_k
        #   M second off p_{k-1} u_{k-1} v_{k-1}
        # (u_k = 1/T_{k-1}, v_k = 1/T_k, lambda folded into the p's), so all of them are one multiply by
        # per-plan weights and one sum: two numpy calls instead of a few dozen.
        self._features = np.zeros((3, n + 2))
        self._inv_pad = np.zeros(n + 2)
        self.intervals = self._features[0, 1:-1]
        self.inv_row = self._inv_pad[1:]
        # [feature, knot k or k+1, k] as a view: entry (f, s, k) is features[f, k + s].
        self._shifted: FloatArray = np.ndarray(
            (3, 2, n1), buffer=self._features, strides=(self._features.strides[0], 8, 8)
        )
        self._weights = _constant_weights(n1).copy()
        self._lam_p = np.zeros(n1 + 2)  # lambda p padded: [0, lambda p, 0]
        self._products = np.empty((6, 3, 2, n1))
        self._products_flat = self._products.reshape(6, 6, n1)
        self._coefficients = np.empty((6, n1))
        self._band = self._coefficients[self._BAND]
        self._a_diag = self._coefficients[self._A_DIAG]
        self._a_off = self._coefficients[self._SIXTH, :-1]
        self.sixth_row = self._coefficients[self._SIXTH]
        self.half_row = self._coefficients[self._HALF]

        # Right-hand sides, joint-major (= LAPACK's column-major (N+1, columns)): the M-solve takes
        # [C Q + D; e_0; e_N], the A-solve C P C Y.
        size = num_joints * n1
        self._rhs = np.zeros((num_joints + 2, n1))
        self._rhs[num_joints, 0] = 1.0
        self._rhs[num_joints + 1, n] = 1.0
        self._rhs_q = self._rhs[:num_joints]
        self._rhs_q_flat = self._rhs_q.reshape(-1)
        self._rhs_a = np.empty((2, n1))
        self._rhs_a_flat = self._rhs_a.reshape(-1)
        # C x for all rows of a C-contiguous (R, N+1) array x at once: flattened, one difference gives
        # each row's N knot-to-knot steps plus one meaningless step to the next row; times the per-piece
        # row [1/T_0 .. 1/T_{N-1}, 0] that step becomes the zero slope outside the row. A flat buffer
        # [0, slopes of row 0, 0, slopes of row 1, 0, ...] then gives C x as one more difference.
        self._slopes = np.zeros(size + 1)
        self._slopes_2d = self._slopes[1:].reshape(num_joints, n1)
        self._slopes_pair = np.zeros(2 * n1 + 1)
        self._slopes_pair_2d = self._slopes_pair[1:].reshape(2, n1)
        self._q = np.empty((num_joints, n1))  # Q, joint-major
        self._q_flat = self._q.reshape(-1)
        self.data_steps = np.zeros((num_joints, n1))  # steps of Q, fixed: C Q needs no difference per refit
        self._data_steps_head = self.data_steps.reshape(-1)[:-1]
        self._cy = np.empty((2, n1))
        self._cy_flat = self._cy.reshape(-1)
        self._kinv = np.empty((2, 2))
        self._residual = np.empty((num_joints, 2))
        self._h = np.empty((num_joints, 2))
        self._w = np.empty((num_joints, n1))
        self._w_flat = self._w.reshape(-1)
        self._cw = np.empty((num_joints, n1))
        self._cw_flat = self._cw.reshape(-1)
        self.stacked = np.empty((2, num_joints, n1))
        self.values_by_joint, self.accelerations_by_joint = self.stacked[0], self.stacked[1]

    def load(
        self,
        data: FloatArray,
        weights_inv: FloatArray,
        mu: float,
        t_ref: float,
        v0: FloatArray,
        a0: FloatArray,
        v_end: FloatArray | None = None,
        a_end: FloatArray | None = None,
    ) -> SplineSolver:
        """Set the plan: data ``(N+1, J)`` (row 0 = start position), ``p_k = 1/w_k`` ``(N+1,)`` (``p_0 = 0``
        for a hard start), ``mu``, ``T_ref``, start velocity/acceleration and end state (default rest)."""
        n, num_joints = self.num_pieces, self.num_joints
        data = np.asarray(data, dtype=float)
        if data.shape != (n + 1, num_joints):
            raise SplineError(f"data has shape {data.shape}, expected ({n + 1}, {num_joints}) for {n} pieces")
        p = self._p
        if np.shape(weights_inv) != p.shape:
            raise SplineError("weights_inv must be (N+1,) and >= 0")
        p[:] = weights_inv
        if np.any(p < 0):
            raise SplineError("weights_inv must be (N+1,) and >= 0")
        self.mu = float(mu)
        self.lam = lam = smoothing_lambda(mu, t_ref)
        q = self._q
        q[:] = data.T
        np.subtract(self._q_flat[1:], self._q_flat[:-1], out=self._data_steps_head)
        self._boundary_acc[:, 0] = a0
        self._boundary_acc[:, 1] = 0.0 if a_end is None else a_end
        # Not an in-place np.negative on this strided column: numpy 2.2 gets that wrong for a stride of
        # 8 doubles (N = 7).
        self._d[:, 0] = -np.asarray(v0, dtype=float)
        self._d[:, n] = 0.0 if v_end is None else v_end
        lp, weights = self._lam_p, self._weights
        np.multiply(p, lam, out=lp[1:-1])
        lp_prev, lp_here, lp_next = lp[:-2], lp[1:-1], lp[2:]
        left = weights[2, 1, 0]
        np.add(lp_prev, lp_here, out=left)
        np.add(lp_here, lp_next, out=weights[2, 1, 1])
        np.add(lp_here, lp_here, out=weights[2, 2, 1])
        np.negative(left, out=weights[1, 1, 0])
        np.negative(lp_prev, out=weights[1, 2, 0])
        np.negative(lp_here, out=weights[1, 2, 1])
        weights[0, 2, 0] = lp_prev
        return self

    def solve(self, intervals: FloatArray | None, validate: bool = True) -> None:
        """Refit for piece durations ``intervals`` ``(N,)``, all > 0 (``None``: ``self.intervals``, as
        updated in place; ``validate=False``: known to be positive)."""
        t, inv_pad, features, inv_row = self.intervals, self._inv_pad, self._features, self.inv_row
        if intervals is not None:
            t[:] = intervals
        if validate and not t.min() > 0.0:
            raise SplineError(f"piece durations must be > 0, got min {t.min()}")
        np.divide(1.0, t, out=inv_pad[1:-1])
        np.multiply(inv_pad, inv_pad, out=features[1])
        np.multiply(inv_pad[:-1], inv_pad[1:], out=features[2, 1:])
        np.multiply(self._weights, self._shifted, out=self._products)
        np.add.reduce(self._products_flat, axis=1, out=self._coefficients)

        # One M-solve (M = A + lambda C P C, pentadiagonal, spec §1.5) for [C Q + D | E^T].
        slopes = self._slopes
        np.multiply(self.data_steps, inv_row, out=self._slopes_2d)
        np.subtract(slopes[1:], slopes[:-1], out=self._rhs_q_flat)
        self._rhs_q += self._d
        _, sol_m, info = lapack.dpbsv(self._band, self._rhs.T)
        if info != 0:
            raise SplineError(
                f"M = A + lambda C P C is not positive definite (LAPACK info {info}); check intervals and weights"
            )
        sol_m = sol_m.T  # (J + 2, N + 1), C-contiguous
        num_joints, lam = self.num_joints, self.lam
        m_free, y = sol_m[:num_joints], sol_m[num_joints:]
        m, w, cw = self.accelerations_by_joint, self._w, self._cw

        if self.constrain_acceleration:
            # One A-solve for X = A^-1 C P C Y, Y = M^-1 E^T (two second differences, see __init__).
            pair, y_flat, cy_flat = self._slopes_pair, y.reshape(-1), self._cy_flat
            np.subtract(y_flat[1:], y_flat[:-1], out=pair[1:-1])
            self._slopes_pair_2d *= inv_row
            np.subtract(pair[1:], pair[:-1], out=cy_flat)
            self._cy *= self._p
            np.subtract(cy_flat[1:], cy_flat[:-1], out=pair[1:-1])
            self._slopes_pair_2d *= inv_row
            np.subtract(pair[1:], pair[:-1], out=self._rhs_a_flat)
            _, _, x, info = lapack.dptsv(self._a_diag, self._a_off, self._rhs_a.T)
            if info != 0:
                raise SplineError(f"A is not positive definite (LAPACK info {info}); check intervals and weights")
            x = x.T  # (2, N + 1)

            # Rank-2 correction (spec §1.6 steps 6-8) with H = (E X)^-1 (E m_u - e) = kappa / mu:
            # m = m_u - X H, and S = Q - P C (lambda m + Z H) = Q - P C (lambda m_u + Y H) because
            # lambda X = A^-1 (M - A) Y = Z - Y exactly (Z = A^-1 E^T is never needed).
            n = self.num_pieces
            (x00, x10), (x01, x11) = x[:, ::n].tolist()
            det = x00 * x11 - x01 * x10
            if not abs(det) > 1e-300 * self.mu**2:
                raise SplineError("the acceleration conditions are degenerate for these intervals; add pieces")
            kinv, h = self._kinv, self._h
            kinv[0, 0], kinv[0, 1], kinv[1, 0], kinv[1, 1] = x11 / det, -x10 / det, -x01 / det, x00 / det
            np.subtract(m_free[:, ::n], self._boundary_acc, out=self._residual)
            np.matmul(self._residual, kinv, out=h)
            np.matmul(h, x, out=m)
            np.subtract(m_free, m, out=m)
            np.matmul(h, y, out=w)
            np.multiply(m_free, lam, out=cw)
            w += cw
        else:
            m[:] = m_free
            np.multiply(m_free, lam, out=w)

        # S = Q - P C w.
        w_flat = self._w_flat
        np.subtract(w_flat[1:], w_flat[:-1], out=slopes[1:-1])
        self._slopes_2d *= inv_row
        np.subtract(slopes[1:], slopes[:-1], out=self._cw_flat)
        cw *= self._p
        np.subtract(self._q, cw, out=self.values_by_joint)

    def times(self) -> FloatArray:
        """Knot times ``(N+1,)`` of the last refit, relative to the plan start."""
        return np.concatenate([[0.0], np.cumsum(self.intervals)])

    def solution(self) -> SplineSolution:
        """The last refit as ``(N+1, J)`` arrays (copies: later refits do not change it)."""
        return SplineSolution(
            times=self.times(),
            values=self.values_by_joint.T.copy(),
            accelerations=self.accelerations_by_joint.T.copy(),
        )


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
    intervals = np.asarray(intervals, dtype=float)
    data = np.asarray(data, dtype=float)
    n = check_plan_shape(intervals, data)
    p = np.asarray(weights_inv, dtype=float)
    if p.shape != (n + 1,):
        raise SplineError("weights_inv must be (N+1,) and >= 0")
    solver = SplineSolver(n, data.shape[1], constrain_acceleration)
    solver.load(data, p, mu, t_ref, v0, a0, v_end, a_end)
    solver.solve(intervals)
    return solver.solution()
