"""When an episode ends, and why: timers, the operator's keys, the source's state, the simulation.

A finished or failed source does not cut the episode at once: the follower stops being fed, the command
comes to rest (plans end at rest), a short tail is recorded, then the episode ends with the reason.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from uttg_collect.pipeline.watchdog import RestDetector


class EpisodeEvents:
    """Flags set from other threads (keyboard, signal handler), read by the loop; cleared per episode."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.clear()
        self.interrupted = False

    def clear(self) -> None:
        with self._lock:
            self.next_episode = False
            self.rerecord = False
            self.stop = False

    def request(self, what: str) -> None:
        """``what`` is ``next``, ``rerecord``, ``stop`` or ``interrupt``."""
        with self._lock:
            if what == "next":
                self.next_episode = True
            elif what == "rerecord":
                self.rerecord = True
            elif what == "stop":
                self.stop = True
            elif what == "interrupt":
                self.interrupted = True
            else:
                raise ValueError(f"unknown episode event {what!r}")


@dataclass(frozen=True)
class EpisodeOutcome:
    reason: str
    discard: bool = False  # do not save (re-record, interrupted)
    stop_session: bool = False  # no further episodes


class EpisodeController:
    """Decides, once per output tick, whether the episode goes on (see module docstring)."""

    def __init__(
        self,
        time_limit_s: float,
        output_period: float,
        events: EpisodeEvents | None = None,
        tail_s: float = 0.5,
        brake_timeout_s: float = 3.0,
    ) -> None:
        self.time_limit_s = time_limit_s
        self.events = events or EpisodeEvents()
        self.tail_s = tail_s
        self.brake_timeout_s = brake_timeout_s
        self.rest = RestDetector(output_period)
        self._stopping: tuple[str, float] | None = None
        self._rest_since: float | None = None

    @property
    def feeding(self) -> bool:
        """False once the source finished or failed: no more inputs go to the follower."""
        return self._stopping is None

    @property
    def stopping_reason(self) -> str | None:
        return None if self._stopping is None else self._stopping[0]

    def step(
        self,
        t: float,
        command: np.ndarray,
        source_finished: bool,
        source_failure: str | None,
        sim_ended: str | None = None,
    ) -> EpisodeOutcome | None:
        """Called after the tick that ends at time ``t``; returns why the episode ends, or None."""
        at_rest = self.rest.update(command)
        ev = self.events
        if ev.interrupted:
            return EpisodeOutcome("interrupted", discard=True, stop_session=True)
        if sim_ended:
            return EpisodeOutcome(f"simulation ended: {sim_ended}")
        if ev.rerecord:
            return EpisodeOutcome("operator: re-record", discard=True)
        if ev.stop:
            return EpisodeOutcome("operator: stop", stop_session=True)
        if ev.next_episode:
            return EpisodeOutcome("operator: next")
        if t >= self.time_limit_s - 1e-9:
            return EpisodeOutcome("time limit" if self._stopping is None else f"time limit ({self._stopping[0]})")
        if self._stopping is None:
            if source_failure:
                self._stopping = (f"source failed: {source_failure}", t)
            elif source_finished:
                self._stopping = ("source finished", t)
        if self._stopping is not None:
            reason, since = self._stopping
            if at_rest:
                self._rest_since = t if self._rest_since is None else self._rest_since
                if t - self._rest_since >= self.tail_s - 1e-9:
                    return EpisodeOutcome(reason)
            else:
                self._rest_since = None
            if t - since > self.brake_timeout_s:
                return EpisodeOutcome(f"{reason} (command not at rest after {self.brake_timeout_s:g} s)")
        return None
