"""The interface every up-conversion method shares: low-rate targets in, a state at any output time out.

State in, state out, time always passed in (Ruckig's control-cycle shape):

    follower.reset(t0, q_robot)
    follower.push(t_i, q_i)          # for each input, in time order
    q, qd, qdd = follower.state(t)   # for any output time t >= the last call's t

``push`` validates the sample: non-finite or wrong-length targets raise :class:`InvalidTargetError` (the
follower stays usable); duplicate, out-of-order and far-future stamps are dropped and counted; targets outside
the position limits are clipped and counted.
"""

from __future__ import annotations

import copy
import enum
from abc import ABC, abstractmethod
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from uttg_collect.errors import UttgError
from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.piecewise import GroupedPlan
from uttg_collect.trajectory.types import FloatArray

State = tuple[FloatArray, FloatArray, FloatArray]


class InvalidTargetError(UttgError, ValueError):
    """A pushed target that cannot be used (NaN/inf, wrong length). The stream may continue."""


class PushStatus(enum.Enum):
    ACCEPTED = "accepted"
    CLIPPED = "clipped"  # accepted after clipping into the position limits
    DROPPED_DUPLICATE = "dropped_duplicate"
    DROPPED_OUT_OF_ORDER = "dropped_out_of_order"
    DROPPED_FUTURE = "dropped_future"

    @property
    def accepted(self) -> bool:
        return self in (PushStatus.ACCEPTED, PushStatus.CLIPPED)


@dataclass
class FollowerStats:
    """Counters and timings a user looks at after a run."""

    accepted: int = 0
    clipped: int = 0
    dropped_duplicate: int = 0
    dropped_out_of_order: int = 0
    dropped_future: int = 0
    plans: int = 0
    plan_seconds: list[float] = field(default_factory=list)

    def count(self, status: PushStatus) -> None:
        if status.accepted:
            self.accepted += 1
        if status is not PushStatus.ACCEPTED:
            name = status.value
            setattr(self, name, getattr(self, name) + 1)

    @property
    def dropped(self) -> int:
        return self.dropped_duplicate + self.dropped_out_of_order + self.dropped_future


class Follower(ABC):
    """Base class: input validation and bookkeeping; subclasses implement the motion."""

    #: a stamp this far ahead of the newest output time is treated as a clock error and dropped
    max_future_s: float = 5.0

    def __init__(self, limits: JointLimits) -> None:
        self.limits = limits
        self.stats = FollowerStats()
        self._last_push_t: float | None = None
        self._last_time: float = -np.inf

    @property
    def num_joints(self) -> int:
        return self.limits.num_joints

    def reset(self, t: float, q: FloatArray) -> None:
        """Start from the robot's actual (resting) position ``q`` at time ``t``."""
        q = self._validated(q)
        self._last_push_t = None
        self._last_time = float(t)
        self._reset(float(t), q)

    def push(self, t: float, q: FloatArray) -> PushStatus:
        """Add the operator's target ``q`` stamped ``t``; returns what happened to it."""
        q = self._validated(q)
        t = float(t)
        if not np.isfinite(t):
            raise InvalidTargetError(f"time stamp {t} is not finite; stamp inputs with the source clock")
        status = PushStatus.ACCEPTED
        if self._last_push_t is not None and t == self._last_push_t:
            status = PushStatus.DROPPED_DUPLICATE
        elif self._last_push_t is not None and t < self._last_push_t:
            status = PushStatus.DROPPED_OUT_OF_ORDER
        elif np.isfinite(self._last_time) and t > self._last_time + self.max_future_s:
            status = PushStatus.DROPPED_FUTURE
        if not status.accepted:
            self.stats.count(status)
            return status
        q, n_clipped = self.limits.clip_position(q)
        if n_clipped:
            status = PushStatus.CLIPPED
        self._last_push_t = t
        self._push(t, q)
        self.stats.count(status)
        return status

    def state(self, t: float) -> State:
        """Commanded position, velocity and acceleration at time ``t`` (non-decreasing across calls)."""
        t = float(t)
        self._last_time = max(self._last_time, t)
        return self._state(t)

    def plan(self) -> GroupedPlan | None:
        """The running plan as coefficients (it ends at rest), or None for a method without one.

        What the live servo continues on its own when the planner falls behind; valid until the next
        ``push``/``state`` call changes it (``plan_version``).
        """
        return None

    @property
    def plan_version(self) -> int:
        """Changes whenever the running plan may have changed."""
        return self.stats.plans

    def skip_to(self, t: float) -> None:
        """The output until ``t`` was the running plan (evaluated by someone else): continue from there.

        A method that re-plans at instants of its own (precise mode at each knot) must not re-plan at one
        before ``t``: the commands sent meanwhile followed the running plan past it.
        """

    def checkpoint(self) -> object:
        """The follower's state, to ``restore`` if ``state`` calls (re-plans) must be undone (not pushes).

        Why: on the wall clock a re-plan that finished after the servo had already passed its start time
        cannot be used (it would not continue the commands sent); the planner puts the follower back and
        re-plans later. Plans are immutable, so a shallow copy (containers copied) is a full snapshot.
        """
        return {
            key: copy.copy(value) if isinstance(value, (deque, list, dict, FollowerStats)) else value
            for key, value in vars(self).items()
        }

    def restore(self, checkpoint: object) -> None:
        vars(self).update(checkpoint)  # type: ignore[call-overload]

    def _validated(self, q: FloatArray) -> FloatArray:
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.num_joints,):
            raise InvalidTargetError(
                f"target has shape {arr.shape}, expected ({self.num_joints},) in the robot's joint order"
            )
        if not np.all(np.isfinite(arr)):
            bad = np.flatnonzero(~np.isfinite(arr)).tolist()
            raise InvalidTargetError(f"target has non-finite values at joints {bad}; the sample was ignored")
        return arr.copy()

    @abstractmethod
    def _reset(self, t: float, q: FloatArray) -> None: ...

    @abstractmethod
    def _push(self, t: float, q: FloatArray) -> None: ...

    @abstractmethod
    def _state(self, t: float) -> State: ...
