"""Dense KKT solution of one plan (spec §1.8): the test oracle for the banded solver."""

from __future__ import annotations

import numpy as np


def dense_matrices(intervals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = len(intervals)
    a = np.zeros((n + 1, n + 1))
    c = np.zeros((n + 1, n + 1))
    for k, t in enumerate(intervals):
        a[k, k] += t / 3
        a[k + 1, k + 1] += t / 3
        a[k, k + 1] = a[k + 1, k] = t / 6
        c[k, k] -= 1 / t
        c[k + 1, k + 1] -= 1 / t
        c[k, k + 1] = c[k + 1, k] = 1 / t
    return a, c


def kkt_solve(intervals, data, weights, mu, t_ref, v0, a0, v_end=0.0, a_end=0.0):
    """Minimise mu|S-Q|^2_W + (1-mu) T_ref^3 m^T A m s.t. A m = C S + D, s_0 = q_0, m_0 = a0, m_N = a_end.

    ``weights`` are w_k (data weights) for k >= 1; the start is hard. One joint (1-D data).
    """
    n = len(intervals)
    a, c = dense_matrices(intervals)
    size = 2 * (n + 1)
    h = np.zeros((size, size))
    g = np.zeros(size)
    w = np.asarray(weights, dtype=float)
    h[: n + 1, : n + 1] = 2 * mu * np.diag(w)
    g[: n + 1] = -2 * mu * w * data
    h[n + 1 :, n + 1 :] = 2 * (1 - mu) * t_ref**3 * a
    rows = []
    rhs = []
    d = np.zeros(n + 1)
    d[0] = -v0
    d[-1] = v_end
    for i in range(n + 1):  # -C S + A m = D
        row = np.zeros(size)
        row[: n + 1] = -c[i]
        row[n + 1 :] = a[i]
        rows.append(row)
        rhs.append(d[i])
    for column, value in ((0, data[0]), (n + 1, a0), (-1, a_end)):  # fixed start, start and end acceleration
        row = np.zeros(size)
        row[column] = 1
        rows.append(row)
        rhs.append(value)
    e = np.array(rows)
    kkt = np.block([[h, e.T], [e, np.zeros((len(rows), len(rows)))]])
    sol = np.linalg.lstsq(kkt, np.concatenate([-g, rhs]), rcond=None)[0]
    return sol[: n + 1], sol[n + 1 : size]
