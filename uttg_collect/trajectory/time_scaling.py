"""Stretch a plan's knot intervals until velocity, acceleration (and jerk) limits hold (spec §3).

The ratio of a piece is ``max_j max(V/v, sqrt(A/a), cbrt(J/j))``: the exponents make it the factor by which
the piece must slow down under exact time scaling. Offending pieces are stretched locally first (a shape-
preserving refit, as MoveIt's iterative spline parameterization does), then the whole plan is stretched.
``lambda`` stays tied to the fixed ``T_ref``, so stretching only slows the motion down.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uttg_collect.trajectory.cubic_trajectory import CubicTrajectory, PiecePeaks
from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.smoothing_spline import SplineSolution, solve_smoothing_spline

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
    peaks: PiecePeaks, limits: JointLimits, use_jerk: bool = True, v0: np.ndarray | None = None, a0: np.ndarray | None = None
) -> np.ndarray:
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
    return ratio.max(axis=1)


def solve_within_limits(
    intervals: np.ndarray,
    data: np.ndarray,
    weights_inv: np.ndarray,
    mu: float,
    t_ref: float,
    v0: np.ndarray,
    a0: np.ndarray,
    limits: JointLimits,
    use_jerk: bool = True,
) -> ScaledPlan:
    """Solve the plan, then stretch intervals until every piece is within limits (or iterations run out)."""
    intervals = np.array(intervals, dtype=float)
    original_duration = float(intervals.sum())
    # Data that itself moves faster than the velocity limit needs at least that much stretch: start there.
    with np.errstate(invalid="ignore", divide="ignore"):
        data_speed = (np.abs(np.diff(data, axis=0)) / limits.velocity).max(axis=1) / intervals
    intervals = intervals * np.maximum(np.nan_to_num(data_speed, nan=0.0) * OVERSHOOT, 1.0)
    unlimited = not (
        np.isfinite(limits.velocity).any()
        or np.isfinite(limits.acceleration).any()
        or (use_jerk and np.isfinite(limits.jerk).any())
    )
    iterations = 0
    while True:
        solution = solve_smoothing_spline(intervals, data, weights_inv, mu, t_ref, v0, a0)
        if unlimited:
            return ScaledPlan(solution, 0.0, iterations)
        ratios = piece_ratios(CubicTrajectory(0.0, solution).peaks(), limits, use_jerk, v0, a0)
        worst = float(ratios.max())
        too_long = solution.times[-1] > MAX_STRETCH * original_duration
        if worst <= 1.0 + TOLERANCE or too_long or iterations >= LOCAL_ITERATIONS + GLOBAL_ITERATIONS:
            return ScaledPlan(solution, worst, iterations)
        if iterations < LOCAL_ITERATIONS:
            stretch = np.where(ratios > 1.0 + TOLERANCE, np.minimum(ratios * OVERSHOOT, MAX_LOCAL_STEP), 1.0)
            intervals = intervals * stretch
        else:
            intervals = intervals * max(worst * OVERSHOOT, MIN_GLOBAL_STEP)
        iterations += 1
