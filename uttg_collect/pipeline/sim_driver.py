"""The command pipeline on the simulated clock: every output tick in turn, in the caller's thread.

Tick ``k`` at ``t_k = k / rate_out``: the source is polled at ``t_k``, its samples go through the input stage
to the planner (in this process, so their outcome is known at once), the source and the watchdog are
checked, and the command of ``t_k`` is computed. Nothing sleeps: a recording runs as fast as the machine
allows, and gives the same result on any machine.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from uttg_collect.pipeline.clocks import SimClock
from uttg_collect.pipeline.command_pipeline import CommandPipeline
from uttg_collect.pipeline.episode_log import InputLog
from uttg_collect.sources.base import EpisodeContext

#: called after each tick with (tick index, its time, its command); returns True to stop
OnTick = Callable[[int, float, np.ndarray], bool]


class SimClockDriver:
    """``start_episode`` then ``tick()`` (one output tick) or ``run(on_tick)`` (until ``on_tick`` says stop)."""

    kind = "sim"

    def __init__(self, pipeline: CommandPipeline, rate_out: float, clock: SimClock | None = None) -> None:
        self.pipeline = pipeline
        self.dt = 1.0 / rate_out
        self.clock = clock or SimClock()
        self.k = 0

    def now(self) -> float:
        return self.clock.now()

    def start_episode(self, t0: float, q0: np.ndarray, log: InputLog, episode: EpisodeContext | None) -> None:
        self.k = math.ceil(t0 / self.dt - 1e-9)
        self.clock.set(t0)
        self.pipeline.start_episode(t0, q0, log, episode)

    def tick(self) -> tuple[int, float, np.ndarray]:
        """Run output tick ``k`` (see module docstring); returns ``(k, t_k, command)``."""
        p, k = self.pipeline, self.k
        t = k * self.dt
        self.clock.set(t)
        p.feed(t)
        p.collect(t)
        p.check(t)
        q = p.command(k, t)
        assert q is not None, "the simulated clock always starts from a known position"
        self.k = k + 1
        return k, t, q

    def run_until(self, t: float) -> np.ndarray | None:
        """Every tick up to ``t`` (inclusive); the last tick's command (None when none was due)."""
        q = None
        while self.k * self.dt <= t + 1e-9:
            q = self.tick()[2]
        return q

    def command_at(self, t: float) -> np.ndarray:
        """Every tick up to ``t``, then the command at ``t`` itself, which may fall between two ticks (a
        LeRobot frame): the plan there, inside the robot's range. On a tick it is that tick's command."""
        q = self.run_until(t)
        if q is not None and abs((self.k - 1) * self.dt - t) < 1e-9:
            return q
        state = self.pipeline.planner.tick(self.k, t)
        assert state is not None, "the simulated clock always starts from a known position"
        return self.pipeline.output.clip(state[0])

    def failure(self) -> str | None:
        """Nothing runs outside the caller's thread that could fail on its own."""
        return None

    def run(self, on_tick: OnTick) -> None:
        while True:
            k, t, q = self.tick()
            if on_tick(k, t, q):
                return
