"""Stretch a plan's knot intervals until velocity, acceleration (and jerk) limits hold (spec §3).

The ratio of a piece is ``max_j max(V/v, sqrt(A/a), cbrt(J/j))``: the exponents make it the factor by which
the piece must slow down under exact time scaling. Offending pieces are stretched locally first (a shape-
preserving refit, as MoveIt's iterative spline parameterization does), then the whole plan is stretched.
``lambda`` stays tied to the fixed ``T_ref``, so stretching only slows the motion down.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from tests.trajectory.numpy_planner.smoothing_spline import SplineError, SplineSolution, SplineSolver, check_plan_shape
from uttg_collect.trajectory.cubic_trajectory import PiecePeaks
from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.types import FloatArray

TOLERANCE = 1e-6
MAX_LOCAL_STEP = 1.5
# Refits converge to the limit only asymptotically; aiming a little below it ends the loop in a few steps.
OVERSHOOT = 1.05
LOCAL_ITERATIONS = 6
GLOBAL_ITERATIONS = 12
MIN_GLOBAL_STEP = 1.15
MAX_STRETCH = 20.0  # a plan that needs more is reported infeasible


@dataclass(frozen=True)
class ScaledPlan:
    solution: SplineSolution
    max_ratio: float  # <= 1 + TOLERANCE when feasible
    iterations: int

    @property
    def feasible(self) -> bool:
        return self.max_ratio <= 1.0 + TOLERANCE


def piece_ratios(
    peaks: PiecePeaks,
    limits: JointLimits,
    use_jerk: bool = True,
    v0: FloatArray | None = None,
    a0: FloatArray | None = None,
) -> FloatArray:
    """``(N,)`` slow-down factor each piece needs (``<= 1`` means within limits).

    The first piece inherits ``v0``/``a0``, which no stretching can change: if they are already beyond a limit
    (limits lowered mid-run), that piece is only asked not to exceed them further.
    """
    v_bound = np.broadcast_to(limits.velocity, peaks.velocity.shape).copy()
    a_bound = np.broadcast_to(limits.acceleration, peaks.acceleration.shape).copy()
    if v0 is not None:
        v_bound[0] = np.maximum(v_bound[0], np.abs(v0))
    if a0 is not None:
        a_bound[0] = np.maximum(a_bound[0], np.abs(a0))
    ratio = np.maximum(peaks.velocity / v_bound, np.sqrt(peaks.acceleration / a_bound))
    if use_jerk:
        ratio = np.maximum(ratio, np.cbrt(peaks.jerk / limits.jerk))
    worst: FloatArray = ratio.max(axis=1)
    return worst


class _PieceRatios:
    """``piece_ratios`` of a ``SplineSolver``'s current refit, with work arrays reused across refits.

    Same quantities as ``CubicTrajectory.peaks`` + ``piece_ratios``, in one pass and with few numpy calls
    (their fixed cost, not the arithmetic, dominates at this size): the velocity at a piece's end is
    ``slope + T (m_k + 2 m_{k+1}) / 6``; its interior extremum ``v_end - T m_{k+1}^2 / (2 (m_{k+1} - m_k))``
    exists iff the acceleration changes sign on the piece (``m_k m_{k+1} < 0``). Both velocities, the end
    acceleration and the jerk times ``T`` are stacked, scaled by reciprocal limits at once, and reduced
    over joints before the square and cube roots (monotone, so the order does not matter).

    Piece quantities live in ``(J, N+1)`` arrays whose last column is unused: flattened, piece k of joint j
    is ``flat[j (N+1) + k]``, so knot-to-knot differences are single contiguous subtractions (one for both
    ``S`` and ``m``, which the solver keeps back to back).
    """

    def __init__(self, solver: SplineSolver) -> None:
        n, num_joints = solver.num_pieces, solver.num_joints
        n1 = n + 1
        size = num_joints * n1
        sm = solver.stacked.reshape(-1)  # [S | m], each joint-major
        self._sm_right, self._sm_left = sm[1:], sm[:-1]
        self._m0, self._m1 = sm[size : 2 * size - 1], sm[size + 1 : 2 * size]
        self._solver = solver
        self._limits: JointLimits | None = None
        self._use_jerk = True
        # Rows: velocity at the end, jerk * T (= the step of m), velocity at the interior extremum,
        # end acceleration. The first two are the steps of [S | m], written by one subtraction.
        self._inv_bounds = np.zeros((4, num_joints, n1))
        self._stack = np.zeros((4, num_joints, n1))
        flat = self._stack.reshape(-1)
        self._steps = flat[: 2 * size - 1]
        self._v_end, self._dm, self._v_dip = flat[: size - 1], flat[size : 2 * size - 1], flat[2 * size : 3 * size - 1]
        self._acc = flat[3 * size : 4 * size - 1]
        self._v_end_2d, self._v_dip_2d = self._stack[0], self._stack[2]
        self._tmp = np.zeros(size)
        self._tmp_head, self._tmp_2d = self._tmp[:-1], self._tmp.reshape(num_joints, n1)
        self._inside = np.zeros(size - 1, dtype=bool)

    def load(self, limits: JointLimits, use_jerk: bool, v0: FloatArray, a0: FloatArray) -> _PieceRatios:
        """Set the limits and the inherited start state of the plan."""
        inv_bounds = self._inv_bounds
        if limits is not self._limits or use_jerk != self._use_jerk:
            terms = limits.planning_terms
            inv_bounds[0] = terms.inv_velocity[:, None]
            inv_bounds[1] = terms.inv_jerk[:, None] if use_jerk else 0.0
            inv_bounds[3] = terms.inv_acceleration[:, None]
            self._limits, self._use_jerk = limits, use_jerk
        # The first piece inherits v0/a0, which no stretching can change (see ``piece_ratios``).
        inv_bounds[0, :, 0] = 1.0 / np.maximum(limits.velocity, np.abs(v0))
        inv_bounds[3, :, 0] = 1.0 / np.maximum(limits.acceleration, np.abs(a0))
        inv_bounds[2] = inv_bounds[0]
        return self

    def __call__(self) -> FloatArray:
        """``(N,)`` slow-down factor each piece needs (``<= 1`` means within limits)."""
        solver = self._solver
        m0, m1, dm = self._m0, self._m1, self._dm
        tmp, tmp_2d, inside, v_end, v_dip = self._tmp_head, self._tmp_2d, self._inside, self._v_end, self._v_dip
        np.subtract(self._sm_right, self._sm_left, out=self._steps)
        self._v_end_2d *= solver.inv_row
        np.multiply(m1, 2.0, out=tmp)
        tmp += m0
        tmp_2d *= solver.sixth_row
        v_end += tmp
        np.multiply(m0, m1, out=tmp)
        np.less(tmp, 0.0, out=inside)
        np.multiply(m1, m1, out=tmp)
        v_dip.fill(0.0)
        np.divide(tmp, dm, out=v_dip, where=inside)
        self._v_dip_2d *= solver.half_row
        np.subtract(v_end, v_dip, out=v_dip)  # the interior extremum where inside, else v_end again
        self._acc[:] = m1
        stack = self._stack
        np.abs(stack, out=stack)
        stack *= self._inv_bounds
        worst = stack.max(axis=1)  # (rows, N+1): over joints
        np.sqrt(worst[3], out=worst[3])
        if self._use_jerk:
            worst[1] *= solver.inv_row
            np.cbrt(worst[1], out=worst[1])
        per_piece: FloatArray = worst.max(axis=0)[:-1]
        return per_piece


_WORKSPACES = threading.local()  # per thread: (pieces, joints) -> (SplineSolver, _PieceRatios)
_MAX_WORKSPACES = 16


def _workspace(num_pieces: int, num_joints: int) -> tuple[SplineSolver, _PieceRatios]:
    """Work arrays for a plan shape, reused by later plans of that shape (allocation is a large part of
    a re-plan's fixed cost). Per thread, so concurrent planners never share them."""
    cache = getattr(_WORKSPACES, "cache", None)
    if cache is None:
        cache = _WORKSPACES.cache = {}
    key = (num_pieces, num_joints)
    entry = cache.get(key)
    if entry is None:
        if len(cache) >= _MAX_WORKSPACES:
            cache.pop(next(iter(cache)))
        solver = SplineSolver(num_pieces, num_joints)
        entry = cache[key] = (solver, _PieceRatios(solver))
    return entry


def solve_within_limits(
    intervals: FloatArray,
    data: FloatArray,
    weights_inv: FloatArray,
    mu: float,
    t_ref: float,
    v0: FloatArray,
    a0: FloatArray,
    limits: JointLimits,
    use_jerk: bool = True,
) -> ScaledPlan:
    """Solve the plan, then stretch intervals until every piece is within limits (or iterations run out).

    One ``SplineSolver`` serves every refit of the plan; only the intervals change between refits.
    """
    intervals = np.array(intervals, dtype=float)
    data = np.asarray(data, dtype=float)
    n = check_plan_shape(intervals, data)
    if not intervals.min() > 0.0:
        raise SplineError(f"piece durations must be > 0, got min {intervals.min()}")
    original_duration = float(intervals.sum())
    terms = limits.planning_terms
    solver, ratios_of = _workspace(n, data.shape[1])
    solver.load(data, weights_inv, mu, t_ref, v0, a0)
    # Data that itself moves faster than the velocity limit needs at least that much stretch: start there.
    data_speed = (np.abs(solver.data_steps) * terms.inv_velocity[:, None]).max(axis=0)[:-1]
    data_speed /= intervals
    intervals *= np.fmax(data_speed * OVERSHOOT, 1.0)  # fmax: NaN (no limit) means no stretch
    solver.solve(intervals)
    if not (terms.finite_velocity_or_acceleration or (use_jerk and terms.finite_jerk)):
        return ScaledPlan(solver.solution(), 0.0, 0)
    ratios_of.load(limits, use_jerk, v0, a0)
    max_duration = MAX_STRETCH * original_duration
    threshold = 1.0 + TOLERANCE
    intervals = solver.intervals  # stretched in place from here on
    iterations = 0
    while True:
        ratios = ratios_of()
        worst = float(ratios.max())
        if worst <= threshold or iterations >= LOCAL_ITERATIONS + GLOBAL_ITERATIONS:
            return ScaledPlan(solver.solution(), worst, iterations)
        if float(np.cumsum(intervals)[-1]) > max_duration:
            return ScaledPlan(solver.solution(), worst, iterations)
        if iterations < LOCAL_ITERATIONS:
            # Local stretch factors lie in [1, MAX_LOCAL_STEP] (1 for NaN ratios): intervals stay valid.
            np.multiply(
                intervals, np.minimum(ratios * OVERSHOOT, MAX_LOCAL_STEP), out=intervals, where=ratios > threshold
            )
        else:
            factor = max(worst * OVERSHOOT, MIN_GLOBAL_STEP)
            if factor != factor:  # NaN ratios: NaN intervals, which the refit would reject
                raise SplineError(f"piece durations must be > 0, got min {factor}")
            intervals *= factor
        iterations += 1
        solver.solve(None, validate=False)
