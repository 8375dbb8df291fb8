"""Two trajectories back to back: the running plan to its rest, then a move from that rest.

Used when no synchronized quintic from the current (moving) state reaches a far target within the limits:
the running plan is feasible and ends at rest, so finishing it and starting a rest-to-rest move there is
always feasible and C2 (both sides of the seam are at rest).
"""

from __future__ import annotations

from uttg_collect.trajectory.piecewise import PiecewisePolynomial, Trajectory
from uttg_collect.trajectory.types import FloatArray


class ChainedTrajectory:
    def __init__(self, first: Trajectory, second: Trajectory) -> None:
        self.first = first
        self.second = second
        self.start_time = first.start_time

    @property
    def end_time(self) -> float:
        return self.second.end_time

    @property
    def end_position(self) -> FloatArray:
        return self.second.end_position

    def piecewise(self) -> PiecewisePolynomial:
        return self.first.piecewise().then(self.second.piecewise())

    def state(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        return self.first.state(t) if t < self.second.start_time else self.second.state(t)
