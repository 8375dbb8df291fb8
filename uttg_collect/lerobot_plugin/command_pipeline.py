"""Source samples -> input stage (IK) -> follower -> command: the teleoperator's pipeline, clock-agnostic.

The drivers (:mod:`sim_driver`, :mod:`live_driver`) decide *when* and *on which thread* each step runs; this
class holds the state and the safety rules they share:

- a dead source (``failure()``, or a ``poll`` that raised) stops the feeding for good and is logged once with
  its reason; the generator's plans end at rest, so the command decelerates within the limits and holds;
- a stall (no accepted input for ``watchdog_s``) is logged once per stall; the command comes to rest by
  itself and resumes with the input;
- the command is clipped into the robot's position limits (the planner may overshoot the grippers' 0..1
  range, see ``pipeline.rig.planning_limits``), so what LeRobot records is what the robot can execute.

Per-sample history is not kept (a LeRobot session may run for hours): :class:`InputTally` stands in for
the episode log and only counts.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Callable

import numpy as np

from uttg_collect.pipeline.feed import push_target
from uttg_collect.pipeline.input_stage import InputStage
from uttg_collect.pipeline.watchdog import InputWatchdog
from uttg_collect.sources.base import EpisodeContext, Sample, Source
from uttg_collect.trajectory.follower import Follower

logger = logging.getLogger(__name__)

Converted = tuple[int, float, np.ndarray]


class InputTally:
    """The part of ``EpisodeLog`` the input stage and ``push_target`` use, as counters only."""

    def __init__(self) -> None:
        self.rows = 0
        self.status: Counter[str] = Counter()

    def add_input(self, row: object) -> int:
        self.rows += 1
        return self.rows - 1

    def set_status(self, row: int, status: str) -> None:
        self.status[status] += 1


class CommandPipeline:
    """One teleoperator's pipeline state (see module docstring). Not thread-safe: drivers lock around it."""

    def __init__(
        self,
        source: Source,
        stage: InputStage,
        new_follower: Callable[[], Follower],
        lower: np.ndarray,
        upper: np.ndarray,
        home: np.ndarray,
        watchdog_s: float,
    ) -> None:
        self.source = source
        self.stage = stage
        self.new_follower = new_follower
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.home = np.asarray(home, dtype=float)
        self.watchdog = InputWatchdog(watchdog_s)
        self.tally = InputTally()
        self.follower: Follower | None = None
        self.feeding = True
        self.failure: str | None = None
        self.episodes = 0
        self._started = False
        self._stall_logged = False
        self._finish_logged = False

    # ------------------------------------------------------------------ episodes
    def start_episode(self, t: float, measured: np.ndarray | None, episode: EpisodeContext) -> None:
        """New episode at pipeline time ``t`` from the robot's ``measured`` joints (None: unknown robot position,
        the follower then starts at the first target)."""
        if self._started:
            self.source.stop_episode()
        start = self.home if measured is None else np.asarray(measured, dtype=float)
        self.stage.reset(start, self.tally)  # type: ignore[arg-type]  # InputTally is the log it needs
        self.source.start_episode(episode)
        self._started = True
        self.follower = None
        if measured is not None:
            self.follower = self.new_follower()
            self.follower.reset(t, start)
        self.watchdog.reset(t)
        self._stall_logged = self._finish_logged = False
        self.episodes += 1

    @property
    def started(self) -> bool:
        """An episode is running (the input stage is reset): inputs may be converted."""
        return self._started

    def stop(self) -> None:
        if self._started:
            self._started = False
            self.source.stop_episode()

    # ------------------------------------------------------------------ inputs
    def poll(self, now: float) -> list[Sample]:
        """New samples; a source that raises is treated as dead (sources promise never to raise)."""
        if not self.feeding:
            return []
        try:
            return self.source.poll(now)
        except Exception as err:  # noqa: BLE001 - any crash of the source ends its input, never the robot
            self.fail(f"{self.source.name} source crashed in poll(): {type(err).__name__}: {err}")
            return []

    def convert(self, samples: list[Sample]) -> list[Converted]:
        """Joint targets of ``samples`` (IK for poses); rejected samples are counted and logged by the stage."""
        out = []
        for sample in samples:
            row, stamp, target = self.stage.process(sample)
            if target is not None:
                out.append((row, stamp, target))
        return out

    def push(self, now: float, converted: list[Converted]) -> None:
        for row, stamp, target in converted:
            if not self.feeding:
                return
            if self.follower is None:  # robot position unknown: start where the operator is
                self.follower = self.new_follower()
                self.follower.reset(now, target)
                self.watchdog.feed(now)
                continue
            push_target(self.follower, self.tally, self.watchdog, now, row, stamp, target)  # type: ignore[arg-type]

    # ------------------------------------------------------------------ safety
    def fail(self, reason: str) -> None:
        if self.failure is None:
            self.failure = reason
            self.feeding = False
            logger.error("uttg teleoperator: input lost (%s). get_action() keeps answering: the command "
                         "decelerates to rest within the limits and holds there; reconnect to resume.", reason)

    def check(self, now: float) -> None:
        """Source failure, end of a finite stream, input stall: logged once each."""
        if self.failure is None:
            reason = self.source.failure()
            if reason:
                self.fail(reason)
        if not self.feeding:
            return
        if self.source.finished():
            if not self._finish_logged:
                self._finish_logged = True
                logger.info("uttg teleoperator: the %s source has delivered its last sample; the command comes "
                            "to rest and holds", self.source.name)
            return
        stalled = self.watchdog.stalled(now)
        if stalled and not self._stall_logged:
            logger.warning("uttg teleoperator: no input for %.2f s; the command comes to rest until input resumes",
                           self.watchdog.timeout_s)
        self._stall_logged = stalled

    # ------------------------------------------------------------------ output
    @property
    def ready(self) -> bool:
        return self.follower is not None

    def command(self, t: float) -> np.ndarray:
        """The generator's position command at pipeline time ``t`` (non-decreasing), clipped into the limits."""
        assert self.follower is not None, "no episode started and no input yet"
        q = self.follower.state(t)[0]
        return np.clip(q, self.lower, self.upper)

    def summary(self) -> dict:
        return {"episodes": self.episodes, "inputs": self.tally.rows, "push": dict(self.tally.status),
                "rejected": self.stage.rejected, "stalls": self.watchdog.stalls, "failure": self.failure}
