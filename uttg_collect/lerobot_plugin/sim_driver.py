"""The teleoperator's pipeline on a uttg sim robot's simulated clock, stepped inside ``get_action()``.

Why synchronous: LeRobot's loop calls ``robot.get_observation()``, ``teleop.get_action()``, then
``robot.send_action()``, and the sim robot advances exactly ``1/fps`` per ``send_action``. With a scripted or
replayed operator nothing happens between two calls that the pipeline could react to, so each
``get_action()`` runs every output tick (``1/rate_out``) since the previous call (poll the source, IK, feed
the generator) and returns the command at the robot's current simulated time. The result does not depend on
the machine's speed or load: a recording is reproducible and its timestamps are exact.
"""

from __future__ import annotations

import math

import numpy as np
from lerobot.utils.errors import DeviceNotConnectedError

from uttg_collect.lerobot_plugin.command_pipeline import CommandPipeline
from uttg_collect.lerobot_plugin.registry import SceneSnapshot, SimLink
from uttg_collect.sources.base import EpisodeContext, SceneView


class SimClockDriver:
    kind = "sim"

    def __init__(self, pipeline: CommandPipeline, link: SimLink, view: SceneView, rate_out: float) -> None:
        self.pipeline = pipeline
        self.link = link
        self.view = view
        self.dt = 1.0 / rate_out
        self._resets: int | None = None
        self._k = 0
        self._now = 0.0

    def now(self) -> float:
        """Pipeline time (simulated seconds of the current episode): the sources' clock."""
        return self._now

    def start(self) -> None:
        """Nothing runs until the robot is connected: the first ``command()`` starts the episode."""

    def command(self) -> np.ndarray:
        try:
            snap = self.link.snapshot()
        except DeviceNotConnectedError as err:
            raise DeviceNotConnectedError(
                f"the uttg teleoperator runs on the sim robot's clock, and that robot is not connected ({err})"
            ) from err
        if snap.resets != self._resets:
            self._begin(snap)
        p = self.pipeline
        t = snap.time
        while self._k * self.dt <= t + 1e-9:
            tick = self._k * self.dt
            self._now = tick
            p.push(tick, p.convert(p.poll(tick)))
            p.check(tick)
            p.command(tick)  # keeps the generator on its servo grid (it re-plans inside state())
            self._k += 1
        self._now = t
        return p.command(t)

    def _begin(self, snap: SceneSnapshot) -> None:
        self._resets = snap.resets
        self._k = math.ceil(snap.time / self.dt - 1e-9)
        self._now = snap.time
        episode = EpisodeContext(index=snap.episode, seed=int(snap.scene.get("seed", 0)), scene=self.view,
                                 initial_scene=dict(snap.scene))
        self.pipeline.start_episode(snap.time, snap.measured, episode)

    def close(self) -> None:
        self.pipeline.stop()
