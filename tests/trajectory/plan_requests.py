"""Random re-plan requests shared by the planner equality tests."""

from __future__ import annotations

import numpy as np

from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.plan_builder import PlanRequest


def random_request(
    rng: np.random.Generator, num_joints: int, knots: int, lim: JointLimits, period: float
) -> PlanRequest:
    """A re-plan from a moving state: smooth targets, sometimes a jump, random start state and weights."""
    q0 = rng.uniform(-0.5, 0.5, num_joints)
    steps = rng.normal(scale=rng.choice([0.005, 0.05, 0.3]), size=(knots, num_joints))
    if rng.random() < 0.3:
        steps[rng.integers(knots)] += rng.normal(scale=1.0, size=num_joints)
    targets = np.clip(q0 + np.cumsum(steps, axis=0), lim.lower, lim.upper)
    qd = rng.uniform(-0.6, 0.6, num_joints) * lim.velocity
    qdd = rng.uniform(-0.6, 0.6, num_joints) * lim.acceleration
    times = np.cumsum(period * rng.uniform(0.5, 1.5, knots))
    weights = np.ones(knots)
    if rng.random() < 0.5:
        weights[-1] = rng.choice([0.3, 3.0])  # a predicted point
    return PlanRequest(0.0, q0, qd, qdd, times, targets, weights)
