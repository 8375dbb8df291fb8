"""What the generator does to each accepted sample before planning: One Euro, then the motion predictor.

The One Euro filter smooths the sample when the method is adaptive (``adaptive_min_cutoff``) and its speed
estimate scales the predictor's lead (``lead_speed``); the predictor learns from the (smoothed) sample and
supplies the predicted knots. Both work joint by joint. Actuator groups of one method (each arm, each
gripper) therefore share one stage over the whole vector: the group owner updates it once per sample and each
group reads its own columns (:class:`GroupInput`), instead of every group running its own filters on its slice.
The numbers are the same either way; the saving is one filter update per group and sample.
"""

from __future__ import annotations

from typing import Protocol

from uttg_collect.trajectory.one_euro import OneEuroFilter
from uttg_collect.trajectory.types import FloatArray, IntArray


class MotionPredictor(Protocol):
    """What the generator needs from a predictor (``uttg_collect.predict`` implements it)."""

    def reset(self) -> None: ...

    def update(self, t: float, q: FloatArray) -> None: ...

    def predict(self, t: float, now: float | None = None) -> FloatArray | None:
        """Predicted target at absolute time ``t`` as known at time ``now``, or None while not ready."""
        ...

    def resized(self, num_joints: int) -> MotionPredictor:
        """A fresh predictor of the same model for ``num_joints`` joints (a stage shared by several groups)."""
        ...


class SampleInput(Protocol):
    """The stage as one generator sees it: its own (:class:`InputStage`) or its columns of a shared one."""

    @property
    def predictor(self) -> MotionPredictor | None: ...

    @property
    def speed(self) -> FloatArray | float: ...

    def reset(self) -> None: ...

    def update(self, t: float, q: FloatArray) -> FloatArray: ...

    def predict(self, at: float, now: float) -> FloatArray | None: ...


class InputStage:
    """One Euro (used if ``smooth`` or ``track_speed``) and an optional predictor over a vector of joints."""

    def __init__(
        self,
        euro: OneEuroFilter,
        predictor: MotionPredictor | None,
        smooth: bool,
        track_speed: bool,
    ) -> None:
        self.euro = euro
        self.predictor = predictor
        self.smooth = smooth  # the planner gets the filtered sample
        self.track_speed = track_speed  # the filter runs for its speed estimate alone
        self.sample: FloatArray | None = None  # the newest sample as the planner gets it

    @property
    def speed(self) -> FloatArray | float:
        """One Euro's low-passed speed estimate (0 before the second sample)."""
        return self.euro.speed

    def resized(self, num_joints: int) -> InputStage:
        """The same filters, fresh, for ``num_joints`` joints."""
        euro = OneEuroFilter(self.euro.min_cutoff, self.euro.beta, self.euro.d_cutoff)
        predictor = None if self.predictor is None else self.predictor.resized(num_joints)
        return InputStage(euro, predictor, self.smooth, self.track_speed)

    def reset(self) -> None:
        self.euro.reset()
        if self.predictor is not None:
            self.predictor.reset()
        self.sample = None

    def update(self, t: float, q: FloatArray) -> FloatArray:
        """Feed an accepted sample; returns it as the planner uses it (filtered if ``smooth``)."""
        if self.smooth or self.track_speed:
            filtered = self.euro(t, q)
            if self.smooth:
                q = filtered  # a convex combination of clipped samples: within the position limits
        if self.predictor is not None:
            self.predictor.update(t, q)
        self.sample = q
        return q

    def predict(self, at: float, now: float) -> FloatArray | None:
        return None if self.predictor is None else self.predictor.predict(at, now)


class GroupInput:
    """One group's columns of an :class:`InputStage` that its owner updates with the whole vector first.

    ``reset`` and ``update`` leave the stage alone (the owner resets and feeds it once for all groups);
    ``update`` returns the group's columns of the sample the stage already took.
    """

    def __init__(self, stage: InputStage, columns: IntArray) -> None:
        self.stage = stage
        self.columns = columns

    @property
    def predictor(self) -> MotionPredictor | None:
        return self.stage.predictor

    @property
    def speed(self) -> FloatArray | float:
        speed = self.stage.speed
        return speed if isinstance(speed, float) else speed[self.columns]

    def reset(self) -> None:
        pass

    def update(self, t: float, q: FloatArray) -> FloatArray:
        if self.stage.sample is None:
            raise RuntimeError("the shared input stage takes each sample before its groups do")
        sample: FloatArray = self.stage.sample[self.columns]
        return sample

    def predict(self, at: float, now: float) -> FloatArray | None:
        predicted = self.stage.predict(at, now)
        return None if predicted is None else predicted[self.columns]
