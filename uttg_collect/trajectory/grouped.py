"""Independent actuator groups (each arm, each gripper) with their own generator.

UTTG shares the knot vector across joints, so time scaling slows every joint to the pace of the worst one.
That is right within one arm (its joints must stay synchronized) but wrong across independent actuators: a
gripper snapping shut, or the other arm of a bimanual robot, must not stall an arm. Each group gets its own
follower of the same method; validation, clipping and stamp checks happen once, for the whole vector, and so
do the per-joint sample filters of UTTG generators (one shared input stage, each group reading its columns).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import cast

import numpy as np

from uttg_collect.trajectory.follower import Follower, State
from uttg_collect.trajectory.generator import OnlineGenerator
from uttg_collect.trajectory.input_stage import GroupInput, InputStage
from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.piecewise import GroupedPlan
from uttg_collect.trajectory.types import FloatArray


class GroupedFollower(Follower):
    def __init__(
        self,
        limits: JointLimits,
        groups: Sequence[Sequence[int]],
        make_member: Callable[[JointLimits], Follower],
    ) -> None:
        super().__init__(limits)
        self.groups = [np.asarray(g, dtype=int) for g in groups]
        covered = np.sort(np.concatenate(self.groups)) if self.groups else np.zeros(0, int)
        if not np.array_equal(covered, np.arange(limits.num_joints)):
            raise ValueError(
                f"joint groups {[g.tolist() for g in self.groups]} must cover joints 0..{limits.num_joints - 1} once each"
            )
        self.members = [make_member(limits.subset(g)) for g in self.groups]
        for member in self.members:
            member.max_future_s = np.inf  # the group checks stamps once, for the whole vector
        self.input = self._shared_input()

    def _shared_input(self) -> InputStage | None:
        """One input stage over all joints when every group runs the same generator (its filters are per
        joint, so the numbers are those of one stage per group), each group reading its own columns."""
        first = self.members[0] if self.members else None
        if not isinstance(first, OnlineGenerator) or not isinstance(first.input, InputStage):
            return None
        if not all(isinstance(m, OnlineGenerator) and m.config == first.config for m in self.members):
            return None
        stage = first.input.resized(self.num_joints)
        for group, member in zip(self.groups, self.members):
            cast(OnlineGenerator, member).use_input(GroupInput(stage, group))
        return stage

    @property
    def plans(self) -> int:
        return sum(m.stats.plans for m in self.members)

    def plan(self) -> GroupedPlan | None:
        out = []
        for group, member in zip(self.groups, self.members):
            plan = member.plan()
            if plan is None:
                return None
            out += [(group[columns], poly) for columns, poly in plan]
        return out

    @property
    def plan_version(self) -> int:
        return self.plans

    def skip_to(self, t: float) -> None:
        for member in self.members:
            member.skip_to(t)

    def checkpoint(self) -> object:
        return super().checkpoint(), [member.checkpoint() for member in self.members]

    def restore(self, checkpoint: object) -> None:
        own, members = cast(tuple[object, list[object]], checkpoint)
        super().restore(own)
        for member, saved in zip(self.members, members):
            member.restore(saved)

    def _reset(self, t: float, q: FloatArray) -> None:
        if self.input is not None:
            self.input.reset()
        for group, member in zip(self.groups, self.members):
            member.reset(t, q[group])

    def _push(self, t: float, q: FloatArray) -> None:
        if self.input is not None:
            self.input.update(t, q)
        for group, member in zip(self.groups, self.members):
            member.push(t, q[group])
        self.stats.plans = self.plans

    def _state(self, t: float) -> State:
        out = np.empty((3, self.num_joints))
        for group, member in zip(self.groups, self.members):
            out[:, group] = member.state(t)
        self.stats.plans = self.plans
        return out[0], out[1], out[2]
