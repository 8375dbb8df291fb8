"""Stretch a plan's knot intervals until velocity, acceleration (and jerk) limits hold (spec §3).

The ratio of a piece is ``max_j max(V/v, sqrt(A/a), cbrt(J/j))``: the exponents make it the factor by which
the piece must slow down under exact time scaling. Offending pieces are stretched locally first (a shape-
preserving refit, as MoveIt's iterative spline parameterization does), then the whole plan is stretched.
``lambda`` stays tied to the fixed ``T_ref``, so stretching only slows the motion down. The loop is the
compiled kernel :func:`uttg_collect.trajectory.compiled.scaling.solve_within_limits`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uttg_collect.trajectory.compiled import scaling
from uttg_collect.trajectory.compiled.arrays import c_floats
from uttg_collect.trajectory.compiled.scaling import TOLERANCE
from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.smoothing_spline import (
    SplineSolution,
    check_plan_shape,
    raise_for_status,
    smoothing_lambda,
)
from uttg_collect.trajectory.types import FloatArray


@dataclass(frozen=True)
class ScaledPlan:
    solution: SplineSolution
    max_ratio: float  # <= 1 + TOLERANCE when feasible
    iterations: int

    @property
    def feasible(self) -> bool:
        return self.max_ratio <= 1.0 + TOLERANCE


def is_limited(limits: JointLimits, use_jerk: bool) -> bool:
    """Whether time scaling has anything to do: some velocity/acceleration (or, with jerk, jerk) limit is finite."""
    terms = limits.planning_terms
    return terms.finite_velocity_or_acceleration or (use_jerk and terms.finite_jerk)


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
    """Solve the plan, then stretch intervals until every piece is within limits (or iterations run out)."""
    intervals = np.array(intervals, dtype=float)
    data = c_floats(data)
    n = check_plan_shape(intervals, data)
    joints = data.shape[1]
    p = c_floats(weights_inv)
    values, accelerations = np.empty((n + 1, joints)), np.empty((n + 1, joints))
    code, worst, iterations = scaling.solve_within_limits(
        intervals, data, p, smoothing_lambda(mu, t_ref), float(mu),
        c_floats(v0), c_floats(a0),
        limits.planning_terms.table, is_limited(limits, use_jerk), use_jerk, values, accelerations,
    )  # fmt: skip
    raise_for_status(code, worst)
    times = np.concatenate([[0.0], np.cumsum(intervals)])
    return ScaledPlan(SplineSolution(times, values, accelerations), worst, iterations)
