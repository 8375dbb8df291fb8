"""Helpers shared by the generator tests: drive a follower and check what it sent."""

from __future__ import annotations

import numpy as np

from uttg_collect.trajectory.follower import Follower, InvalidTargetError
from uttg_collect.trajectory.limits import JointLimits


def bounded_limits(num_joints: int = 3) -> JointLimits:
    return JointLimits(
        lower=np.full(num_joints, -1.5),
        upper=np.full(num_joints, 1.5),
        velocity=np.full(num_joints, 2.0),
        acceleration=np.full(num_joints, 15.0),
        jerk=np.full(num_joints, 600.0),
    )


def drive(follower: Follower, events: list[tuple[float, np.ndarray]], t_end: float, rate: float = 1000.0):
    """Push each (arrival time, target) when the clock reaches it; sample state() at ``rate``."""
    times = np.arange(0.0, t_end, 1.0 / rate)
    states = np.empty((len(times), 3, follower.num_joints))
    k = 0
    for n, t in enumerate(times):
        while k < len(events) and events[k][0] <= t:
            try:
                follower.push(events[k][0], events[k][1])
            except InvalidTargetError:
                pass
            k += 1
        states[n] = follower.state(t)
    return times, states


def assert_feasible_and_c2(states: np.ndarray, dt: float, limits: JointLimits, rel: float = 1e-6) -> None:
    """Within position/velocity/acceleration limits, and q, qd, qdd change only as their bounded derivatives allow."""
    q, qd, qdd = states[:, 0], states[:, 1], states[:, 2]
    assert np.all(np.isfinite(states))
    assert np.all(q >= limits.lower - 1e-9) and np.all(q <= limits.upper + 1e-9)
    assert np.all(np.abs(qd) <= limits.velocity * (1 + rel) + 1e-9)
    assert np.all(np.abs(qdd) <= limits.acceleration * (1 + rel) + 1e-9)
    # Finite differences of what was sent are averages of the true derivatives: bounded by the limits.
    assert np.all(np.abs(np.diff(q, axis=0)) / dt <= limits.velocity * (1 + rel) + 1e-9)
    assert np.all(np.abs(np.diff(q, n=2, axis=0)) / dt**2 <= limits.acceleration * (1 + rel) + 1e-6)
    # C2 across re-plans: no jump in velocity or acceleration between consecutive samples.
    assert np.all(np.abs(np.diff(qd, axis=0)) <= limits.acceleration * dt * (1 + rel) + 1e-9)
    assert np.all(np.abs(np.diff(qdd, axis=0)) <= limits.jerk * dt * (1 + rel) + 1e-9)
