"""Turn a start state and a few future (time, target) knots into one time-scaled plan.

Shared by both generator modes: it inserts points until the plan has at least 4 pieces (with fewer, the
smoothing spline has no free parameter left and ignores its targets — spec §1.6), builds the weights
(hard start, targets 1, predicted point ``w_pred``, inserted points ``w_ins``) and runs time scaling.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tests.trajectory.numpy_planner.time_scaling import solve_within_limits
from uttg_collect.trajectory.cubic_trajectory import CubicTrajectory
from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.plan_builder import PlanRequest
from uttg_collect.trajectory.types import BoolArray, FloatArray

MIN_PIECES = 4
TAIL_WEIGHT = 0.1


def _braking_time(velocity: FloatArray, limits: JointLimits) -> float:
    """Time to stop from ``velocity`` at the acceleration limit, plus the jerk-limited ramps (the slowest
    joint with a finite acceleration limit; 0 if there is none)."""
    terms = limits.planning_terms
    t = float(np.fmax.reduce(np.abs(velocity) * terms.brake_inv_acceleration + terms.brake_ramp))  # NaN-skipping
    return t if t > -np.inf else 0.0


@dataclass(frozen=True)
class BuiltPlan:
    trajectory: CubicTrajectory
    knot_times: FloatArray  # absolute time of each requested target after scaling (K,)
    feasible: bool  # within velocity/acceleration/jerk limits
    in_range: bool  # within position limits (or no further out than a start already beyond them)


def _insert_points(
    times: FloatArray, values: FloatArray, inv_w: FloatArray, inserted_inv_w: float
) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
    """Split the longest interval (earliest on ties) at its midpoint until there are MIN_PIECES pieces."""
    is_original: BoolArray = np.ones(len(times), dtype=bool)
    while len(times) - 1 < MIN_PIECES:
        k = int(np.argmax(np.diff(times)))
        mid_t = 0.5 * (times[k] + times[k + 1])
        mid_v = 0.5 * (values[k] + values[k + 1])
        times = np.insert(times, k + 1, mid_t)
        values = np.insert(values, k + 1, mid_v, axis=0)
        inv_w = np.insert(inv_w, k + 1, inserted_inv_w)
        is_original = np.insert(is_original, k + 1, False)
    return times, values, inv_w, is_original


def build_plan(
    request: PlanRequest,
    limits: JointLimits,
    mu: float,
    t_ref: float,
    inserted_weight: float = 1.0,
    use_jerk: bool = True,
) -> BuiltPlan:
    """Solve the smoothing spline through the request's knots within the limits."""
    rel = np.concatenate(([0.0], np.asarray(request.knot_times, dtype=float) - request.start_time))
    values = np.concatenate((np.asarray(request.q, dtype=float)[None, :], np.asarray(request.targets, dtype=float)))
    inv_w = np.concatenate(([0.0], 1.0 / np.asarray(request.weights, dtype=float)))
    # Every plan ends at rest; when the last interval is too short to brake from the current speed, time
    # scaling would slow the whole plan down. A loosely weighted tail knot one braking time later gives
    # the stop its room instead.
    braking = _braking_time(request.qd, limits)
    has_tail = braking > rel[-1] - rel[-2]
    if has_tail:
        rel = np.append(rel, rel[-1] + braking)
        values = np.concatenate((values, values[-1:]))
        inv_w = np.append(inv_w, 1.0 / TAIL_WEIGHT)
    rel, values, inv_w, is_original = _insert_points(rel, values, inv_w, 1.0 / inserted_weight)
    scaled = solve_within_limits(np.diff(rel), values, inv_w, mu, t_ref, request.qd, request.qdd, limits, use_jerk)
    trajectory = CubicTrajectory(request.start_time, scaled.solution)
    knot_times = request.start_time + scaled.solution.times[is_original][1 : len(request.knot_times) + 1]
    # Overshooting a position limit cannot be fixed by slowing down: reported separately.
    in_range = trajectory.stays_within(*limits.allowed_range(request.q))
    return BuiltPlan(trajectory=trajectory, knot_times=knot_times, feasible=scaled.feasible, in_range=in_range)
