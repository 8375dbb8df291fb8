"""Turn a start state and a few future (time, target) knots into one time-scaled plan.

Shared by both generator modes: it inserts points until the plan has at least 4 pieces (with fewer, the
smoothing spline has no free parameter left and ignores its targets — spec §1.6), builds the weights
(hard start, targets 1, predicted point ``w_pred``, inserted points ``w_ins``) and runs time scaling; every
plan ends at rest, with a loosely weighted tail knot when the last interval is too short to brake in. One
compiled call (:func:`uttg_collect.trajectory.compiled.plan.build_plan`) does all of it.
"""

from __future__ import annotations

from dataclasses import dataclass

from uttg_collect.trajectory.compiled import plan
from uttg_collect.trajectory.compiled.arrays import c_floats
from uttg_collect.trajectory.compiled.scaling import TOLERANCE
from uttg_collect.trajectory.cubic_trajectory import CubicTrajectory
from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.smoothing_spline import SplineError, raise_for_status, smoothing_lambda
from uttg_collect.trajectory.time_scaling import is_limited
from uttg_collect.trajectory.types import FloatArray


@dataclass(frozen=True)
class PlanRequest:
    """Everything a plan depends on; ``knot_times`` are absolute and strictly after ``start_time``."""

    start_time: float
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    knot_times: FloatArray  # (K,)
    targets: FloatArray  # (K, J)
    weights: FloatArray  # (K,) data weight of each target (1 = real target)


@dataclass(frozen=True)
class BuiltPlan:
    trajectory: CubicTrajectory
    knot_times: FloatArray  # absolute time of each requested target after scaling (K,)
    feasible: bool  # within velocity/acceleration/jerk limits
    in_range: bool  # within position limits (or no further out than a start already beyond them)


def build_plan(
    request: PlanRequest,
    limits: JointLimits,
    mu: float,
    t_ref: float,
    inserted_weight: float = 1.0,
    use_jerk: bool = True,
) -> BuiltPlan:
    """Solve the smoothing spline through the request's knots within the limits."""
    targets = c_floats(request.targets)
    q, qd, qdd = (c_floats(x) for x in (request.q, request.qd, request.qdd))
    knot_times, weights = c_floats(request.knot_times), c_floats(request.weights)
    joints = limits.num_joints
    if targets.ndim != 2 or targets.shape[0] < 1 or targets.shape[1] != joints:
        raise SplineError(f"targets must be (K >= 1, {joints}) for {joints} joints, got {targets.shape}")
    count = targets.shape[0]
    if q.shape != (joints,) or qd.shape != (joints,) or qdd.shape != (joints,):
        raise SplineError(f"q, qd and qdd must be ({joints},), got {q.shape}, {qd.shape}, {qdd.shape}")
    if knot_times.shape != (count,) or weights.shape != (count,):
        raise SplineError(f"knot_times and weights must be ({count},), got {knot_times.shape}, {weights.shape}")
    code, worst, times, values, accelerations, intervals, b, jerk, knot_times, in_range, _ = plan.build_plan(
        float(request.start_time), q, qd, qdd, knot_times, targets, weights, limits.planning_terms.table,
        is_limited(limits, use_jerk), use_jerk, float(mu), smoothing_lambda(mu, t_ref), float(inserted_weight),
    )  # fmt: skip
    raise_for_status(code, worst)
    trajectory = CubicTrajectory.from_coefficients(request.start_time, times, values, accelerations, intervals, b, jerk)
    # Overshooting a position limit cannot be fixed by slowing down: reported separately.
    return BuiltPlan(trajectory, knot_times, feasible=worst <= 1.0 + TOLERANCE, in_range=in_range)
