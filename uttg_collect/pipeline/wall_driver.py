"""The command pipeline on the wall clock: an input thread, a servo thread, the planner in its child process.

- input thread (``uttg-input``): polls the source and hands each sample to the planner process as it
  arrives (IK of pose samples happens there), so planning follows the input, as in the paper;
- planner process (:mod:`planner_process`): computes each tick's command ``lookahead`` ticks ahead of the
  wall clock into shared memory, so a slow plan never delays a tick nor holds this process's GIL;
- servo thread (``uttg-servo``, real-time where the OS allows it, :mod:`priority`): at each tick ``t_k`` it
  takes tick ``k``'s command (or continues the published plan when the planner fell behind), through the
  output guard, records what the planner did with the inputs, checks the source and the watchdog, and hands
  the command to ``on_tick`` — which steps a simulation and records frames (``uttg-record``) or publishes the
  command (the LeRobot teleoperator).

``on_tick`` runs on the servo thread and may start a new episode from there (``start_episode``).
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Callable

import numpy as np

from uttg_collect.pipeline.clocks import WallClock
from uttg_collect.pipeline.command_pipeline import CommandPipeline
from uttg_collect.pipeline.episode_log import InputLog
from uttg_collect.pipeline.planner_process import PlannerProcess
from uttg_collect.pipeline.priority import make_servo_realtime
from uttg_collect.sources.base import EpisodeContext

logger = logging.getLogger(__name__)

#: called after each tick with (tick index, its time, its command or None before the first, lateness [s]);
#: returns True to stop
OnTick = Callable[[int, float, "np.ndarray | None", float], bool]


class _Worker(threading.Thread):
    """A daemon thread that records the exception that ended it."""

    def __init__(self, name: str, target: Callable[[], None]) -> None:
        super().__init__(name=name, daemon=True)
        self._target_fn = target
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            self._target_fn()
        except BaseException as err:  # reported by failure(), never lost
            self.error = err
            logger.exception("%s thread failed", self.name)


class WallClockDriver:
    """``start_episode``, then ``start(on_tick)``; ``stop``/``join`` (see module docstring)."""

    kind = "wall"

    def __init__(
        self,
        pipeline: CommandPipeline,
        rate_out: float,
        clock: WallClock | None = None,
        max_lag_ticks: int | None = None,
        realtime: bool = True,
    ) -> None:
        """``max_lag_ticks``: a servo this many ticks late skips to the current tick instead of catching up
        (for a robot that only takes the newest command); None: every tick is run. ``realtime``: ask for
        real-time scheduling of the servo thread (:mod:`priority`)."""
        if not isinstance(pipeline.planner, PlannerProcess):
            raise TypeError("the wall clock plans in a child process: give the pipeline a PlannerProcess")
        self.pipeline = pipeline
        self.planner: PlannerProcess = pipeline.planner
        self.dt = 1.0 / rate_out
        self.clock = clock or WallClock()
        self.max_lag_ticks = max_lag_ticks
        self.wants_realtime = realtime
        #: whether the current servo thread runs at real-time priority (None until one starts)
        self.realtime: bool | None = None
        self._lock = threading.Lock()  # the source and input stage: input thread vs episode starts
        self._stop = threading.Event()
        self._input: _Worker | None = None
        self._servo_thread: _Worker | None = None
        self._k0 = self._episodes = 0

    def now(self) -> float:
        return self.clock.now()

    def start_episode(
        self, t0: float, q0: np.ndarray, log: InputLog, episode: EpisodeContext | None, wait_for_target: bool = False
    ) -> None:
        """A new episode from tick ``ceil(t0 / dt)`` on; safe to call from ``on_tick``."""
        with self._lock:
            self._k0 = math.ceil(t0 / self.dt - 1e-9)
            self._episodes += 1
            self.pipeline.start_episode(t0, q0, log, episode, wait_for_target, epoch=self.clock.epoch)

    def start(self, on_tick: OnTick) -> None:
        self._stop.clear()
        self._input = _Worker("uttg-input", self._input_loop)
        self._servo_thread = _Worker("uttg-servo", lambda: self._servo(on_tick))
        for thread in self._workers:
            thread.start()

    # ------------------------------------------------------------------ threads
    def _input_loop(self) -> None:
        p = self.pipeline
        while not self._stop.is_set():
            with self._lock:
                arrived = p.feed(self.clock.now()) if p.started else 0
            if not arrived:
                if p.feeding and p.started:
                    p.source.wait(0.002)
                else:
                    self._stop.wait(0.005)

    def _servo(self, on_tick: OnTick) -> None:
        p, board, dt = self.pipeline, self.planner.board, self.dt
        # every start() runs a new servo thread (uttg-record: one per episode), so each one asks
        self.realtime = self.wants_realtime and make_servo_realtime()
        k = self._k0
        while not self._stop.is_set():
            t = k * dt
            late = self.clock.sleep_until(t)
            if self.max_lag_ticks is not None and late > self.max_lag_ticks * dt:
                k = int(self.clock.now() / dt)
                t = k * dt
            board.begin_tick(k)
            q = p.command(k, t, late)
            board.mark_sent(k)
            p.collect(t + dt)
            p.check(t + dt)
            episodes = self._episodes
            if on_tick(k, t, q, late):
                return
            k = self._k0 if self._episodes != episodes else k + 1  # on_tick may start a new episode

    # ------------------------------------------------------------------ end
    @property
    def _workers(self) -> list[_Worker]:
        return [t for t in (self._input, self._servo_thread) if t is not None]

    @property
    def running(self) -> bool:
        return self._servo_thread is not None and self._servo_thread.is_alive()

    def join(self, timeout: float | None = None) -> None:
        """Wait for the servo thread (it ends when ``on_tick`` says stop)."""
        if self._servo_thread is not None:
            self._servo_thread.join(timeout)

    def stop(self) -> None:
        self._stop.set()
        for thread in self._workers:
            thread.join(timeout=2.0)

    def failure(self) -> str | None:
        """Why the input thread or the planner process ended (None while healthy)."""
        for thread in self._workers:
            if thread.error is not None:
                return f"{thread.name} thread failed: {type(thread.error).__name__}: {thread.error}"
        if self.planner.error is not None:
            return f"planner failed: {self.planner.error}"
        if not self.planner.alive:
            return "the planner process exited"
        return None

    @property
    def servo_error(self) -> BaseException | None:
        return self._servo_thread.error if self._servo_thread is not None else None
