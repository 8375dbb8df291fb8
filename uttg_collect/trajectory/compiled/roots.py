"""Real roots of a small polynomial inside an interval, by bracketing between the roots of its derivatives.

Why not a companion matrix (numpy's ``polyroots``): one eigenvalue problem per joint and derivative would
cost more than the rest of a PTP move. Between consecutive roots of ``p'`` the polynomial is monotone, so
each sign change brackets exactly one root, found by bisection to the last bit; starting from the linear
derivative and working up gives every root of ``p`` where it changes sign (a root where ``p`` only touches
zero is found when it is also a root of ``p'``). Coefficients are in the power basis, lowest degree first.
"""

from __future__ import annotations

import numpy as np

from uttg_collect.trajectory.compiled.jit import kernel
from uttg_collect.trajectory.types import FloatArray


@kernel
def polyval(c: FloatArray, degree: int, x: float) -> float:
    """``sum_i c[i] x^i`` for ``i <= degree`` (Horner)."""
    value = float(c[degree])
    for i in range(degree - 1, -1, -1):
        value = value * x + c[i]
    return value


@kernel
def _bisect(c: FloatArray, degree: int, a: float, b: float, fa: float) -> float:
    """The root of the monotone ``p`` on ``[a, b]`` where ``p(a)`` and ``p(b)`` have opposite signs."""
    while True:
        mid = 0.5 * (a + b)
        if mid <= a or mid >= b:  # a and b are adjacent floats; a is inside the caller's open interval
            return a
        f = polyval(c, degree, mid)
        if f == 0.0:
            return mid
        if (f < 0.0) == (fa < 0.0):
            a, fa = mid, f
        else:
            b = mid


@kernel
def real_roots(c: FloatArray, lo: float, hi: float, out: FloatArray) -> int:
    """Write the real roots of ``p`` strictly inside ``(lo, hi)`` (ascending) to ``out``; return how many.

    Trailing zero coefficients are ignored; a constant has no roots. ``out`` needs ``len(c) - 1`` entries."""
    degree = c.shape[0] - 1
    while degree > 0 and c[degree] == 0.0:
        degree -= 1
    if degree == 0:
        return 0
    # derivatives[d] = the d-th derivative of p (degree - d), lowest degree first
    derivatives = np.zeros((degree, degree + 1))
    for i in range(degree + 1):
        derivatives[0, i] = c[i]
    for d in range(1, degree):
        for i in range(degree - d + 1):
            derivatives[d, i] = derivatives[d - 1, i + 1] * (i + 1)
    breaks = np.empty(degree + 1)  # lo, the roots found one level down, hi
    count = 0  # roots of the current level
    for d in range(degree - 1, -1, -1):
        level = derivatives[d]
        level_degree = degree - d
        breaks[0] = lo
        for i in range(count):
            breaks[i + 1] = out[i]
        breaks[count + 1] = hi
        found = 0
        fa = polyval(level, level_degree, lo)
        for i in range(count + 1):
            a, b = breaks[i], breaks[i + 1]
            fb = polyval(level, level_degree, b)
            if fa == 0.0 and a > lo:
                out[found] = a
                found += 1
            elif fa != 0.0 and fb != 0.0 and (fa < 0.0) != (fb < 0.0):  # signs: the product can underflow
                out[found] = _bisect(level, level_degree, a, b, fa)
                found += 1
            fa = fb
        count = found
    return count
