"""A plan as plain numbers: piecewise polynomials in absolute time, at rest after the last piece.

Why: the live servo must be able to evaluate the running plan on its own. When the planner falls behind
(a stalled process, a slow IK solve), the servo continues the last plan toward its rest instead of holding the
last command and jumping later. A plan therefore crosses the process boundary as coefficients, not objects:
``to_flat``/``from_flat`` pack a whole (possibly grouped) plan into one float64 vector.

Piece ``k`` covers ``[breaks[k], breaks[k+1])`` with ``q = sum_i coeffs[k, i] * (t - breaks[k]) ** i``;
every plan type pads to degree 5 (the PTP quintic), so the layout is fixed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from uttg_collect.errors import UttgError
from uttg_collect.trajectory.types import FloatArray, IntArray

DEGREE = 5
WIDTH = DEGREE + 1


class PlanPackingError(UttgError, ValueError):
    """A flat plan that does not fit its buffer or does not parse (a programming error, never input)."""


@dataclass(frozen=True)
class PiecewisePolynomial:
    """``breaks`` ``(S+1,)`` absolute times, ``coeffs`` ``(S, 6, J)`` power basis in local time."""

    breaks: FloatArray
    coeffs: FloatArray

    def __post_init__(self) -> None:
        if self.coeffs.ndim != 3 or self.coeffs.shape[1] != WIDTH or len(self.breaks) != len(self.coeffs) + 1:
            raise PlanPackingError(f"breaks {self.breaks.shape} and coeffs {self.coeffs.shape} do not match")

    @property
    def num_joints(self) -> int:
        return self.coeffs.shape[2]

    @property
    def end_time(self) -> float:
        return float(self.breaks[-1])

    def _piece(self, t: float) -> tuple[FloatArray, float, bool]:
        if t >= self.breaks[-1]:
            return self.coeffs[-1], float(self.breaks[-1] - self.breaks[-2]), True
        k = max(int(np.searchsorted(self.breaks, t, side="right")) - 1, 0)
        return self.coeffs[k], max(float(t - self.breaks[k]), 0.0), False

    def position(self, t: float) -> FloatArray:
        """Position at absolute ``t``: the start before the first piece, the final rest after the last."""
        c, x, _ = self._piece(t)
        q: FloatArray = c[DEGREE].copy()
        for i in range(DEGREE - 1, -1, -1):
            q *= x
            q += c[i]
        return q

    def state(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, velocity and acceleration at ``t`` (zero velocity and acceleration after the end)."""
        c, x, done = self._piece(t)
        powers = x ** np.arange(WIDTH)
        q = powers @ c
        if done:
            return q, np.zeros_like(q), np.zeros_like(q)
        i = np.arange(1, WIDTH)
        qd = (i * powers[:-1]) @ c[1:]
        qdd = (i[1:] * i[:-1] * powers[:-2]) @ c[2:]
        return q, qd, qdd

    @classmethod
    def from_pieces(cls, starts: FloatArray, ends: FloatArray, coeffs: FloatArray) -> PiecewisePolynomial:
        """Pieces given by start/end times and ``(S, d+1, J)`` coefficients of any degree d <= 5."""
        padded = np.zeros((coeffs.shape[0], WIDTH, coeffs.shape[2]))
        padded[:, : coeffs.shape[1]] = coeffs
        return cls(np.append(np.asarray(starts, dtype=float), float(ends[-1])), padded)

    def until(self, t_end: float) -> PiecewisePolynomial:
        """The pieces that start before ``t_end``, the last one cut there (followed by a constant if short)."""
        keep = max(int(np.searchsorted(self.breaks[:-1], t_end, side="left")), 1)
        breaks = self.breaks[: keep + 1].copy()
        coeffs = self.coeffs[:keep]
        if breaks[-1] < t_end:  # ends at rest before t_end: hold its final position until then
            rest = np.zeros((1, WIDTH, self.num_joints))
            rest[0, 0] = self.position(self.end_time)
            coeffs = np.concatenate([coeffs, rest])
            breaks = np.append(breaks, t_end)
        breaks[-1] = t_end
        return PiecewisePolynomial(breaks, coeffs)

    def then(self, other: PiecewisePolynomial) -> PiecewisePolynomial:
        """This plan up to ``other``'s start, then ``other``."""
        head = self.until(float(other.breaks[0]))
        return PiecewisePolynomial(
            np.concatenate([head.breaks[:-1], other.breaks]), np.concatenate([head.coeffs, other.coeffs])
        )

    def since(self, t: float) -> PiecewisePolynomial:
        """The pieces still to run at ``t`` (the whole plan if ``t`` is before its start)."""
        k = min(max(int(np.searchsorted(self.breaks, t, side="right")) - 1, 0), len(self.coeffs) - 1)
        return PiecewisePolynomial(self.breaks[k:], self.coeffs[k:])


class Trajectory(Protocol):
    """A running plan as the generator uses it (``CubicTrajectory``, ``QuinticTrajectory``, ``ChainedTrajectory``)."""

    @property
    def start_time(self) -> float: ...

    @property
    def end_time(self) -> float: ...

    @property
    def end_position(self) -> FloatArray: ...

    def state(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]: ...

    def piecewise(self) -> PiecewisePolynomial: ...


#: a plan of several independent actuator groups: (joint columns, that group's plan)
GroupedPlan = Sequence[tuple[IntArray, PiecewisePolynomial]]


def evaluate_state(plan: GroupedPlan, t: float, num_joints: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Position, velocity and acceleration ``(num_joints,)`` each of a grouped plan at ``t``."""
    out = np.empty((3, num_joints))
    for columns, poly in plan:
        out[:, columns] = poly.state(t)
    return out[0], out[1], out[2]


def end_time(plan: GroupedPlan) -> float:
    """When every group of the plan is at rest."""
    return max(poly.end_time for _, poly in plan)


def flat_size(plan: GroupedPlan) -> int:
    return 1 + sum(2 + len(cols) + len(p.breaks) + p.coeffs.size for cols, p in plan)


def to_flat(plan: GroupedPlan, out: FloatArray) -> int:
    """Write ``plan`` into ``out`` (float64); returns the number of values used."""
    n = flat_size(plan)
    if n > len(out):
        raise PlanPackingError(f"plan needs {n} values, the buffer holds {len(out)}")
    out[0] = len(plan)
    i = 1
    for columns, poly in plan:
        pieces = len(poly.coeffs)
        out[i], out[i + 1] = len(columns), pieces
        i += 2
        out[i : i + len(columns)] = columns
        i += len(columns)
        out[i : i + pieces + 1] = poly.breaks
        i += pieces + 1
        out[i : i + poly.coeffs.size] = poly.coeffs.ravel()
        i += poly.coeffs.size
    return i


def from_flat(flat: FloatArray) -> list[tuple[IntArray, PiecewisePolynomial]]:
    """Inverse of :func:`to_flat` (copies, so the buffer may be reused)."""
    try:
        groups = int(flat[0])
        i, plan = 1, []
        for _ in range(groups):
            cols, pieces = int(flat[i]), int(flat[i + 1])
            i += 2
            columns = flat[i : i + cols].astype(int)
            i += cols
            breaks = flat[i : i + pieces + 1].copy()
            i += pieces + 1
            coeffs = flat[i : i + pieces * WIDTH * cols].reshape(pieces, WIDTH, cols).copy()
            i += pieces * WIDTH * cols
            plan.append((columns, PiecewisePolynomial(breaks, coeffs)))
    except (ValueError, IndexError) as err:
        raise PlanPackingError(f"flat plan does not parse: {err}") from err
    return plan
