"""Operator input in, safe joint commands out: the one place where timing and safety behaviour live.

``source -> input stage -> planner (IK, predictor, follower) -> output guard -> command``, with no clock of
its own: the two drivers decide when each step runs (:mod:`sim_driver`: every output tick in turn, in this
thread; :mod:`wall_driver`: an input thread, a servo thread, the planner in a child process). The rules are
the same on both clocks:

- inputs: every sample is logged; a bad one is rejected and counted, the stream goes on; a sample stamped
  in the future of the wall clock (left over from a previous episode) is dropped as stale;
- a dead source (``failure()``, or a ``poll`` that raised) stops the feeding for good, logged once with its
  reason; the end of a finite stream is logged once; a stall (no accepted input for ``watchdog_s``) is
  logged once per stall. The generator ends every plan at rest, so in all three cases the command comes to
  rest within the limits by itself, and resumes with the input after a stall;
- output: the command of each tick passes the output guard (:mod:`command_output`), and when the planner
  has not computed a tick (the child process stalled), the plan it published is continued instead.
"""

from __future__ import annotations

import logging

import numpy as np

from uttg_collect.pipeline.command_output import CommandOutput
from uttg_collect.pipeline.episode_log import InputLog
from uttg_collect.pipeline.input_stage import InputStage
from uttg_collect.pipeline.planner import Planner, PushResult
from uttg_collect.pipeline.planner_process import PlannerProcess
from uttg_collect.pipeline.watchdog import InputWatchdog
from uttg_collect.sources.base import EpisodeContext, Source

logger = logging.getLogger(__name__)

#: a sample whose arrival is this far past the ``now`` its poll was called with was stamped on a previous
#: episode's clock (seconds ahead). Not 1 ms: a datagram that arrives while a poll waits for the GIL is a few
#: ms in its future, and a CI run under load dropped one valid sample of a soak that way [s]
STALE_AFTER_S = 0.05

#: push outcomes that count as input for the watchdog
ACCEPTED = ("accepted", "clipped")


class CommandPipeline:
    """One pipeline per session; ``start_episode`` before each episode (see module docstring)."""

    def __init__(
        self,
        source: Source,
        stage: InputStage,
        planner: Planner | PlannerProcess,
        output: CommandOutput,
        watchdog_s: float,
        drop_stale: bool = False,
    ) -> None:
        self.source, self.stage, self.planner, self.output = source, stage, planner, output
        self.watchdog = InputWatchdog(watchdog_s)
        self.drop_stale = drop_stale
        self.log: InputLog | None = None
        self.feeding = True
        self.failure: str | None = None
        self.stale_inputs = 0
        self._started = self._stall_logged = self._finish_logged = False

    # ------------------------------------------------------------------ episodes
    def start_episode(
        self,
        t0: float,
        q0: np.ndarray,
        log: InputLog,
        episode: EpisodeContext | None,
        wait_for_target: bool = False,
        epoch: float = 0.0,
    ) -> None:
        """A new episode at ``t0`` from joints ``q0`` (``wait_for_target``: the robot's position is unknown, the
        command starts at the first target); ``episode`` None: the source's episode was started by the caller."""
        if self._started and episode is not None:
            self.source.stop_episode()
        self.log = log
        self.stage.reset(log)
        self.output.reset(None if wait_for_target else q0)
        self.watchdog.reset(t0)
        self.feeding, self.failure, self.stale_inputs = True, None, 0
        self._stall_logged = self._finish_logged = False
        if episode is not None:
            self.source.start_episode(episode)
        self._started = True
        self.planner.start(t0, q0, wait_for_target, epoch)

    @property
    def started(self) -> bool:
        return self._started

    def stop(self) -> None:
        """The source's episode ends (the planner keeps its state for ``end``)."""
        if self._started:
            self._started = False
            self.source.stop_episode()

    # ------------------------------------------------------------------ inputs
    def feed(self, now: float) -> int:
        """Poll the source at ``now`` and hand its samples to the planner; returns how many arrived."""
        if not self.feeding or self.log is None:
            return 0
        try:
            samples = self.source.poll(now)
        except Exception as err:  # noqa: BLE001 - a crashing source ends its input, never the robot
            self.fail(f"{self.source.name} source crashed in poll(): {type(err).__name__}: {err}")
            return 0
        for sample in samples:
            if self.drop_stale and sample.t_arrival > now + STALE_AFTER_S:  # stamped on a previous episode's clock
                self.stale_inputs += 1
                continue
            index, stamp, row = self.stage.prepare(sample)
            if row.reason is not None:
                self.log.set_status(index, "invalid")
            elif self.feeding:
                if row.target is not None:
                    self.planner.push(index, stamp, row.target, now)
                elif row.poses is not None:
                    self.planner.push_pose(index, stamp, row.poses, row.gripper, now)
        return len(samples)

    def collect(self, now: float) -> None:
        """Record what the planner did with the pushed inputs; accepted ones feed the watchdog at ``now``."""
        self.record(self.planner.results(), now)

    def record(self, results: list[PushResult], now: float) -> None:
        if self.log is None:  # no episode yet: nothing was pushed
            return
        for index, status, target, pos_err, rot_err, reason in results:
            row = self.log.row(index)
            if row is not None:
                if target is not None:
                    row.target, row.ik_pos_err_mm, row.ik_rot_err_deg = target, pos_err, rot_err
                if reason is not None:
                    self.stage.reject(row, reason)
            self.log.set_status(index, status)
            if status in ACCEPTED:
                self.watchdog.feed(now)

    # ------------------------------------------------------------------ safety
    def fail(self, reason: str) -> None:
        """The input is lost for good: no more feeding; the command comes to rest and holds."""
        if self.failure is None:
            self.failure, self.feeding = reason, False
            logger.error("input lost (%s): the command decelerates to rest within the limits and holds", reason)

    def check(self, now: float) -> bool:
        """Source failure, end of a finite stream, input stall (each logged once); True while stalled."""
        if not self._started:  # the servo runs before the first episode (a sim robot's scene starts it)
            return False
        if self.failure is None:
            reason = self.source.failure()
            if reason:
                self.fail(reason)
        if not self.feeding:
            return False
        if self.source.finished():
            if not self._finish_logged:
                self._finish_logged = True
                logger.info("the %s source has delivered its last sample; the command comes to rest", self.source.name)
            return False
        stalled = self.watchdog.stalled(now)
        if stalled and not self._stall_logged:
            logger.warning(
                "no input for %.2f s: the command comes to rest until input resumes", self.watchdog.timeout_s
            )
        self._stall_logged = stalled
        return stalled

    # ------------------------------------------------------------------ output
    def command(self, k: int, t: float, late: float | None = None) -> np.ndarray | None:
        """The command of output tick ``k`` at time ``t``, through the output guard, logged; None while the
        command waits for its first target."""
        planned = self.planner.tick(k, t)
        board = self.planner.board
        if planned is not None:
            q = self.output.send(*planned)
        elif not self.output.started:
            return None
        elif board is not None:
            q = self.output.continue_plan(board, t)
        else:
            q = self.output.hold()
        if self.log is not None:
            self.log.add_command(t, q, late)
        return q

    def counters(self) -> dict[str, int]:
        return {
            "input_rejected": self.stage.rejected,
            "watchdog_stalls": self.watchdog.stalls,
            "stale_inputs": self.stale_inputs,
            **self.output.counters(),
        }
