"""Banded symmetric positive definite solves for many right-hand sides (the spline's two systems).

``M = A + lambda C P C`` is pentadiagonal and ``A`` tridiagonal (spec §1.5); both are factored in place
(``L D L^T`` with a unit lower ``L``, as LAPACK's ``dpttrf`` does for tridiagonal matrices) and every
column of the right-hand side ``(N+1, R)`` is solved against the same factor. The factors keep reciprocal
pivots, so the solves multiply instead of divide (a division costs several multiplications, and the solves
are most of a re-plan). A non-positive pivot means the matrix is not positive definite: the solves return
False and leave their outputs undefined.
"""

from __future__ import annotations

from uttg_collect.trajectory.compiled.jit import kernel
from uttg_collect.trajectory.types import FloatArray


@kernel
def solve_pentadiagonal(diag: FloatArray, off1: FloatArray, off2: FloatArray, rhs: FloatArray) -> bool:
    """Solve ``M x = rhs`` in place of ``rhs`` ``(n >= 3, R)``; ``M`` given by its diagonal ``(n,)``, first and
    second super-diagonals ``(n-1,)``/``(n-2,)``; those three are overwritten by the ``L D L^T`` factor
    (``1 / D[k]``, ``L[k+1, k]``, ``L[k+2, k]``). ``L D L^T`` rather than Cholesky: no square roots on the
    factorization's dependency chain."""
    n, cols = rhs.shape
    for k in range(n):
        pivot = diag[k]
        if k >= 2:
            # M[k, k-2] = l2 d[k-2];  M[k, k-1] = l2 l1[k-2] d[k-2] + l1 d[k-1]
            e2 = off2[k - 2]
            off2[k - 2] = e2 * diag[k - 2]
            off1[k - 1] -= e2 * off1[k - 2]
            pivot -= e2 * off2[k - 2]
        if k >= 1:
            e1 = off1[k - 1]
            off1[k - 1] = e1 * diag[k - 1]
            pivot -= e1 * off1[k - 1]
        if not pivot > 0.0:
            return False
        diag[k] = 1.0 / pivot
    # L z = rhs (unit lower)
    for c in range(cols):
        rhs[1, c] -= off1[0] * rhs[0, c]
    for k in range(2, n):
        l1, l2 = off1[k - 1], off2[k - 2]
        for c in range(cols):
            rhs[k, c] -= l1 * rhs[k - 1, c] + l2 * rhs[k - 2, c]
    # D L^T x = z
    for c in range(cols):
        rhs[n - 1, c] *= diag[n - 1]
    for c in range(cols):
        rhs[n - 2, c] = rhs[n - 2, c] * diag[n - 2] - off1[n - 2] * rhs[n - 1, c]
    for k in range(n - 3, -1, -1):
        l1, l2, inv = off1[k], off2[k], diag[k]
        for c in range(cols):
            rhs[k, c] = rhs[k, c] * inv - (l1 * rhs[k + 1, c] + l2 * rhs[k + 2, c])
    return True


@kernel
def solve_tridiagonal(diag: FloatArray, off: FloatArray, rhs: FloatArray) -> bool:
    """Solve ``A x = rhs`` in place of ``rhs`` ``(n >= 2, R)``; ``A`` by its diagonal ``(n,)`` and
    off-diagonal ``(n-1,)``, overwritten by ``1 / D`` and the unit lower factor of ``L D L^T``."""
    n, cols = rhs.shape
    for k in range(n):
        if k >= 1:
            factor = off[k - 1] * diag[k - 1]
            pivot = diag[k] - factor * off[k - 1]
            off[k - 1] = factor
        else:
            pivot = diag[0]
        if not pivot > 0.0:
            return False
        diag[k] = 1.0 / pivot
    for k in range(1, n):
        factor = off[k - 1]
        for c in range(cols):
            rhs[k, c] -= factor * rhs[k - 1, c]
    for c in range(cols):
        rhs[n - 1, c] *= diag[n - 1]
    for k in range(n - 2, -1, -1):
        factor, inv = off[k], diag[k]
        for c in range(cols):
            rhs[k, c] = rhs[k, c] * inv - factor * rhs[k + 1, c]
    return True
