"""The teleoperator's ``get_action()`` on either clock, over the project's one command pipeline.

- :class:`SimTeleopClock`: on a uttg sim robot's simulated clock. LeRobot's loop calls
  ``robot.get_observation()``, ``teleop.get_action()``, ``robot.send_action()``, and the sim robot advances
  exactly ``1/fps`` per ``send_action``; with a scripted or replayed operator nothing happens between two
  calls that the pipeline could react to, so each ``get_action()`` runs every output tick up to the robot's
  simulated time (:class:`~uttg_collect.pipeline.sim_driver.SimClockDriver`) and returns the last one's
  command. The result does not depend on the machine's speed or load.
- :class:`WallTeleopClock`: live input (leader arms, pose streams) and robots the teleoperator cannot see.
  The :class:`~uttg_collect.pipeline.wall_driver.WallClockDriver` runs the servo at ``rate_out`` with the
  planner in a child process (planning never holds LeRobot's GIL); ``get_action()`` returns the newest
  command without blocking. With a real robot, LeRobot's loop rate (``--fps``) is the rate commands reach it.

Both start a new episode whenever a linked sim robot resets its scene. A session may last hours, so inputs
are counted, not kept (:class:`~uttg_collect.pipeline.episode_log.InputCounts`).
"""

from __future__ import annotations

import contextlib
import threading

import numpy as np
from lerobot.utils.errors import DeviceNotConnectedError

from uttg_collect.lerobot_plugin.errors import NoCommandError
from uttg_collect.lerobot_plugin.registry import SceneSnapshot, SimLink
from uttg_collect.pipeline.clocks import responsive_threads
from uttg_collect.pipeline.command_pipeline import CommandPipeline
from uttg_collect.pipeline.episode_log import InputCounts
from uttg_collect.pipeline.sim_driver import SimClockDriver
from uttg_collect.pipeline.wall_driver import WallClockDriver
from uttg_collect.sources.base import EpisodeContext, SceneView


class _Episodes:
    """Follows a linked sim robot's scene resets; counts inputs over the whole session."""

    def __init__(self, pipeline: CommandPipeline, view: SceneView) -> None:
        self.pipeline, self.view = pipeline, view
        self.counts = InputCounts()
        self.episodes = 0
        self._resets: int | None = None

    def new_scene(self, snap: SceneSnapshot) -> EpisodeContext | None:
        """The episode to start for ``snap`` (None: the same scene as before)."""
        if snap.resets == self._resets:
            return None
        self._resets = snap.resets
        self.episodes += 1
        return EpisodeContext(
            index=snap.episode, seed=int(snap.scene.get("seed", 0)), scene=self.view, initial_scene=dict(snap.scene)
        )

    def summary(self) -> dict:
        p = self.pipeline
        return {
            "episodes": self.episodes,
            "inputs": self.counts.rows,
            "push": dict(self.counts.status),
            "rejected": p.stage.rejected,
            "stalls": p.watchdog.stalls,
            "failure": p.failure,
        }


class SimTeleopClock(_Episodes):
    kind = "sim"

    def __init__(self, driver: SimClockDriver, link: SimLink, view: SceneView) -> None:
        super().__init__(driver.pipeline, view)
        self.driver, self.link = driver, link

    def now(self) -> float:
        """Pipeline time (simulated seconds of the current episode): the sources' clock."""
        return self.driver.now()

    def start(self) -> None:
        """Nothing runs until the robot is connected: the first ``command()`` starts the episode."""

    def command(self) -> np.ndarray:
        try:
            snap = self.link.snapshot()
        except DeviceNotConnectedError as err:
            raise DeviceNotConnectedError(
                f"the uttg teleoperator runs on the sim robot's clock, and that robot is not connected ({err})"
            ) from err
        episode = self.new_scene(snap)
        if episode is not None:
            self.driver.start_episode(snap.time, snap.measured, self.counts, episode)
        return self.driver.command_at(snap.time)

    def close(self) -> None:
        self.pipeline.stop()


class WallTeleopClock(_Episodes):
    kind = "wall"

    def __init__(
        self,
        driver: WallClockDriver,
        view: SceneView,
        link: SimLink | None,
        home: np.ndarray,
        first_input_timeout_s: float,
    ) -> None:
        super().__init__(driver.pipeline, view)
        self.driver, self.link, self.clock = driver, link, driver.clock
        self.home = np.asarray(home, dtype=float)
        self.first_input_timeout_s = first_input_timeout_s
        self._latest: np.ndarray | None = None
        self._ready = threading.Event()
        self._exit = contextlib.ExitStack()

    def now(self) -> float:
        return self.driver.now()

    def start(self) -> None:
        """The clock runs since ``clock.start()``; without a sim robot the command starts at the first input."""
        if self.link is None:
            self.driver.start_episode(
                0.0, self.home, self.counts, EpisodeContext(index=0, seed=0, scene=self.view), wait_for_target=True
            )
        self._exit.enter_context(responsive_threads())
        self.driver.start(self._on_tick)

    def _on_tick(self, k: int, t: float, q: np.ndarray | None, late: float) -> bool:
        if self.link is not None and self.link.is_connected:
            with contextlib.suppress(ConnectionError):  # disconnected meanwhile
                snap = self.link.snapshot()
                episode = self.new_scene(snap)
                if episode is not None:
                    self.driver.start_episode(t + self.driver.dt, snap.measured, self.counts, episode)
        if q is not None:
            self._latest = q
            self._ready.set()
        return False

    def command(self) -> np.ndarray:
        if not self._ready.wait(self.first_input_timeout_s):
            source = self.pipeline.source
            why = self.pipeline.failure or source.failure() or self.driver.failure()
            raise NoCommandError(
                f"no command after {self.first_input_timeout_s:g} s: "
                + (
                    f"the input failed ({why})"
                    if why
                    else f"the {source.name} source delivered nothing to start from"
                    if self.link is None
                    else "the uttg sim robot has not published its scene (is it connected?)"
                )
                + ". Check the input device, or raise --teleop.first_input_timeout_s."
            )
        latest = self._latest
        assert latest is not None
        return latest.copy()

    def close(self) -> None:
        try:
            self.driver.stop()
            self.pipeline.stop()
        finally:
            self._exit.close()
            self.driver.planner.close()
