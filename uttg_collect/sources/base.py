"""What every input source shares: the ``Sample`` it yields, the scene it may look at, its life cycle.

A source is polled by the pipeline, never the other way round, so the same class runs on the simulated
clock (deterministic, as fast as the machine allows) and on the wall clock (live):

    source.open(context)              # connect the device / bind the socket (raises SourceStartError)
    source.start_episode(episode)     # scene view, seed
    samples = source.poll(now)        # everything that has arrived by pipeline time ``now``
    source.wait(timeout)              # live: block until something may have arrived
    source.stop_episode(); source.close()

Sources know nothing of IK, trajectories or datasets, and nothing of how pipeline time is kept: the pipeline
hands them its clock (``SourceContext.now``) and maps foreign time stamps itself (``foreign_clock``).
"""

from __future__ import annotations

import logging
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from uttg_collect.errors import UttgError

logger = logging.getLogger(__name__)


class SourceError(UttgError, RuntimeError):
    """Base class of input-source errors."""


class SourceStartError(SourceError):
    """A source that cannot start; the message names the device, port or file."""


class SourceConfigError(SourceError, ValueError):
    """A source configuration that cannot work (unknown joint name, bad rate, missing secret)."""


@dataclass(frozen=True)
class Sample:
    """One operator input event.

    ``t`` is the source's own time stamp (pipeline time unless the source has a ``foreign_clock``),
    ``t_arrival`` the pipeline time at which it became available. Exactly one of ``q`` (joint targets in
    the follower's action order, ``(A,)``) or ``poses`` (TCP targets in the robot base frame,
    ``(E, 4, 4)``, with optional normalized ``gripper`` ``(G,)``) is set.
    """

    t: float
    t_arrival: float
    q: np.ndarray | None = None
    poses: np.ndarray | None = None
    gripper: np.ndarray | None = None
    seq: int = -1

    @property
    def kind(self) -> str:
        return "joints" if self.q is not None else "poses"


class SceneView(Protocol):
    """What a source may observe of the scene (the scripted operator looks at it, a human would too)."""

    @property
    def time(self) -> float: ...

    def object_state(self) -> np.ndarray:
        """Free-joint poses of the task objects, ``(K*7,)``: x, y, z, qw, qx, qy, qz each."""
        ...

    def measured_action(self) -> np.ndarray:
        """The robot's measured joints in the action layout ``(A,)``."""
        ...

    def tcp_poses(self) -> np.ndarray:
        """Measured TCP poses ``(E, 4, 4)`` in the robot base frame."""
        ...


@dataclass
class SourceContext:
    """What the pipeline tells a source when it opens it."""

    action_names: tuple[str, ...]
    home_action: np.ndarray
    num_end_effectors: int
    #: action indices of the normalized grippers, in the order pose samples give ``gripper`` values
    gripper_indices: tuple[int, ...] = ()
    #: pipeline clock (seconds); live sources stamp arrivals with it
    now: Callable[[], float] = time.perf_counter
    #: task/env name (the scripted operator picks its script from it)
    env_name: str = ""

    @property
    def num_grippers(self) -> int:
        return len(self.gripper_indices)


@dataclass
class EpisodeContext:
    """Per-episode information: index, seed, and the scene as the pipeline shows it."""

    index: int
    seed: int
    scene: SceneView
    initial_scene: dict = field(default_factory=dict)


class Source(ABC):
    """Base class of input sources (see module docstring)."""

    #: short name used in logs and metadata
    name: str = "source"
    #: "joints" or "poses": what the samples carry
    kind: str = "joints"
    #: True when the source reads a device or socket and therefore needs the wall clock
    live: bool = False
    #: True when ``Sample.t`` is on the source's own clock and must be mapped by the pipeline
    foreign_clock: bool = False

    def __init__(self) -> None:
        self.stats: dict[str, int] = {}
        self._failure: str | None = None

    @property
    @abstractmethod
    def nominal_rate(self) -> float:
        """Nominal input rate [Hz] (the trajectory generator's input period and IK step come from it)."""

    def open(self, context: SourceContext) -> None:
        """Connect devices / bind sockets. Raise :class:`SourceStartError` naming what failed."""
        self.context = context

    def start_episode(self, episode: EpisodeContext) -> None:
        """Called after the scene was reset, before the first ``poll``."""

    @abstractmethod
    def poll(self, now: float) -> list[Sample]:
        """Samples that arrived by pipeline time ``now``, oldest first. Never blocks, never raises."""

    def wait(self, timeout: float) -> None:
        """Block until a sample may be available (at most ``timeout`` seconds); live mode only."""
        time.sleep(max(0.0, timeout))

    def finished(self) -> bool:
        """True when a finite stream (script, recording) has delivered its last sample."""
        return False

    def failure(self) -> str | None:
        """Why the source died mid-episode (device unplugged, thread crashed), or None when healthy."""
        return self._failure

    def initial_scene(self, episode_index: int) -> dict[str, np.ndarray] | None:
        """Object poses to reset the scene to for this episode (a replayed recording's), or None."""
        return None

    def stop_episode(self) -> None:
        """Called when the episode ends (the pipeline stops polling)."""

    def close(self) -> None:
        """Release devices and sockets; safe to call twice."""

    def describe(self) -> dict:
        """JSON-able description stored in each episode's metadata."""
        return {"type": self.name, "kind": self.kind, "nominal_rate_hz": self.nominal_rate}

    def discard_pending(self) -> int:
        """Drop what arrived before the episode started (between episodes, during the scene reset).

        Such samples are stale: the operator moved on and the robot was reset. The count is logged once and
        kept in ``stats["dropped_before_start"]``. Sources with a background receiver call this from
        ``start_episode``.
        """
        stale = len(self.poll(0.0))
        if stale:
            self.count("dropped_before_start", stale)
            logger.info("%s: discarded %d sample(s) that arrived before the episode started", self.name, stale)
        return stale

    def count(self, key: str, n: int = 1) -> None:
        self.stats[key] = self.stats.get(key, 0) + n
