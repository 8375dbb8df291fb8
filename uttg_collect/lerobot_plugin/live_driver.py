"""The teleoperator's pipeline on the wall clock: an input thread and a servo thread, as in ``uttg-record``.

- input thread (``uttg-teleop-input``): polls the source, runs the input stage (IK) and queues joint targets;
- servo thread (``uttg-teleop-servo``): at every output tick ``k / rate_out`` it feeds queued targets to the
  generator, checks the source and the watchdog, and publishes the command of that tick;
- ``command()`` (LeRobot's ``get_action()``) returns the latest published command, at most one output period
  old, without ever blocking on IK or planning.

Used for live input (leader arms, pose streams) and for robots the teleoperator cannot see (real LeRobot
robots): then the loop rate of the LeRobot script (``--fps``) is the rate commands reach the robot at, and
``rate_out`` only sets how finely the generator's motion is resolved in time.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import threading

import numpy as np

from uttg_collect.lerobot_plugin.command_pipeline import CommandPipeline
from uttg_collect.lerobot_plugin.errors import NoCommandError
from uttg_collect.lerobot_plugin.registry import SimLink
from uttg_collect.pipeline.clocks import WallClock, responsive_threads
from uttg_collect.sources.base import EpisodeContext, SceneView

logger = logging.getLogger(__name__)

#: ticks the servo thread may fall behind before it skips ahead instead of catching up
MAX_LAG_TICKS = 5


class WallClockDriver:
    kind = "wall"

    def __init__(
        self,
        pipeline: CommandPipeline,
        rate_out: float,
        view: SceneView,
        link: SimLink | None = None,
        first_input_timeout_s: float = 5.0,
    ) -> None:
        self.pipeline = pipeline
        self.dt = 1.0 / rate_out
        self.view = view
        self.link = link
        self.first_input_timeout_s = first_input_timeout_s
        self.clock = WallClock()
        self._lock = threading.Lock()  # the source and input stage: input thread vs episode starts
        self._inbox: queue.SimpleQueue = queue.SimpleQueue()
        self._generation = 0
        self._resets: int | None = None
        self._latest: np.ndarray | None = None
        self._ready = threading.Event()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._exit = contextlib.ExitStack()

    def now(self) -> float:
        return self.clock.now()

    def start(self) -> None:
        """Start the threads; the clock runs since construction (or the caller's ``clock.start()``)."""
        if self.link is None:  # the robot's position is unknown: the follower starts at the first input
            self.pipeline.start_episode(0.0, None, EpisodeContext(index=0, seed=0, scene=self.view))
        self._exit.enter_context(responsive_threads())
        for name, target in (("uttg-teleop-input", self._input_loop), ("uttg-teleop-servo", self._servo_loop)):
            thread = threading.Thread(target=target, name=name, daemon=True)
            thread.start()
            self._threads.append(thread)

    # ------------------------------------------------------------------ threads
    def _input_loop(self) -> None:
        p = self.pipeline
        while not self._stop.is_set():
            if not p.started:  # the sim robot has not published its first scene yet
                self._stop.wait(0.005)
                continue
            with self._lock:
                generation = self._generation
                try:
                    converted = p.convert(p.poll(self.clock.now()))
                except Exception as err:  # noqa: BLE001 - the input stage failing ends the input, not the robot
                    p.fail(f"input stage failed: {type(err).__name__}: {err}")
                    converted = []
            for item in converted:
                self._inbox.put((generation, item))
            if not converted:
                if not p.feeding:
                    self._stop.wait(0.05)
                else:
                    p.source.wait(0.002)

    def _servo_loop(self) -> None:
        k = 0
        while not self._stop.is_set():
            t = k * self.dt
            late = self.clock.sleep_until(t)
            if late > MAX_LAG_TICKS * self.dt:
                k = int(self.clock.now() / self.dt)
                t = k * self.dt
            try:
                self._tick(t)
            except Exception as err:  # noqa: BLE001 - keep answering with the last command, say why
                self.pipeline.fail(f"servo tick failed: {type(err).__name__}: {err}")
                logger.debug("servo tick failure", exc_info=True)
            k += 1

    def _tick(self, t: float) -> None:
        p = self.pipeline
        if self.link is not None:
            self._follow_link(t)
        while True:
            try:
                generation, item = self._inbox.get_nowait()
            except queue.Empty:
                break
            if generation == self._generation:
                p.push(t, [item])
        p.check(t)
        if p.ready:
            self._latest = p.command(t)
            self._ready.set()

    def _follow_link(self, t: float) -> None:
        """Start a new episode whenever the sim robot (re)set its scene."""
        link = self.link
        if link is None or not link.is_connected:
            return
        try:
            snap = link.snapshot()
        except ConnectionError:  # disconnected meanwhile
            return
        if snap.resets == self._resets:
            return
        with self._lock:
            self._resets = snap.resets
            self._generation += 1
            episode = EpisodeContext(index=snap.episode, seed=int(snap.scene.get("seed", 0)), scene=self.view,
                                     initial_scene=dict(snap.scene))
            self.pipeline.start_episode(t, snap.measured, episode)

    # ------------------------------------------------------------------ output
    def command(self) -> np.ndarray:
        if not self._ready.wait(self.first_input_timeout_s):
            source = self.pipeline.source
            why = self.pipeline.failure or source.failure()
            raise NoCommandError(
                f"no command after {self.first_input_timeout_s:g} s: "
                + (f"the input failed ({why})" if why else
                   f"the {source.name} source delivered nothing to start from" if self.link is None else
                   "the uttg sim robot has not published its scene (is it connected?)")
                + ". Check the input device, or raise --teleop.first_input_timeout_s."
            )
        latest = self._latest
        assert latest is not None
        return latest.copy()

    def close(self) -> None:
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self._threads = []
        self._exit.close()
        with self._lock:
            self.pipeline.stop()
