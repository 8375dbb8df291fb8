"""A recording session: episodes one after the other, each saved (or discarded) in the dataset.

Episode ``i`` of the dataset uses scene seed ``seed + i``, so a resumed dataset continues the sequence and a
re-recorded episode gets the same scene again. On a terminal a progress bar per episode shows frames, the
sim/real-time factor and the successes so far; elsewhere (a log file, CI) a line every
:data:`LOG_EVERY_S` seconds and one per episode, never carriage-return updates.

An episode whose follower accepted no input at all (a pose stream nobody sent to, a leader that was not
moving data) is reported with a warning and, unless ``save_empty``, not saved; :data:`MAX_EMPTY_IN_A_ROW`
such episodes in a row end the session.
"""

from __future__ import annotations

import logging
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from uttg_collect.pipeline.clocks import SimClock, WallClock
from uttg_collect.pipeline.episode import EpisodeResult, EpisodeSpec, ProgressFn
from uttg_collect.pipeline.episode_end import EpisodeEvents
from uttg_collect.pipeline.episode_meta import episode_meta, servo_counters
from uttg_collect.pipeline.frames import EpisodeRecorder, Frame, FrameSink
from uttg_collect.pipeline.rig import Rig

logger = logging.getLogger(__name__)

#: without a terminal: a progress log line at most this often within an episode [s]
LOG_EVERY_S = 10.0
#: this many episodes in a row without any input end the session
MAX_EMPTY_IN_A_ROW = 3


@dataclass
class SessionSettings:
    num_episodes: int = 3
    episode_time_s: float = 12.0
    seed: int = 0
    clock: str = "sim"  # "sim" or "wall"
    task: str = ""
    labels: dict[str, Any] = field(default_factory=dict)
    progress: bool = True
    #: give up after this many consecutive discarded (re-recorded) episodes
    max_retries: int = 100
    #: save episodes that received no valid input (by default they are reported and not saved)
    save_empty: bool = False


@dataclass
class SessionSummary:
    saved: list[int] = field(default_factory=list)
    successes: int = 0
    discarded: int = 0
    #: episodes that received no valid input
    empty: int = 0
    stop_reason: str | None = None
    results: list[EpisodeResult] = field(default_factory=list)

    @property
    def success_rate(self) -> float:
        return self.successes / len(self.saved) if self.saved else 0.0


def make_clock(kind: str) -> SimClock | WallClock:
    """The clock a session runs on; open the source with its ``now`` (``rig.open_source(clock.now)``)."""
    return WallClock() if kind == "wall" else SimClock()


class _Tee:
    def __init__(self, sinks: list[FrameSink]) -> None:
        self.sinks = sinks

    def add_frame(self, frame: Frame) -> None:
        for sink in self.sinks:
            sink.add_frame(frame)


class RecordingSession:
    """Runs ``settings.num_episodes`` episodes on ``rig`` into ``recorder`` (a ``DatasetRecorder`` or None)."""

    def __init__(
        self,
        rig: Rig,
        settings: SessionSettings,
        recorder: EpisodeRecorder | None = None,
        events: EpisodeEvents | None = None,
        display: FrameSink | None = None,
        on_episode: Callable[[EpisodeResult, int | None], None] | None = None,
        clock: SimClock | WallClock | None = None,
    ) -> None:
        if settings.clock not in ("sim", "wall"):
            raise ValueError(f"clock must be 'sim' or 'wall', got {settings.clock!r}")
        if rig.source.live and settings.clock == "sim":
            raise ValueError(f"source {rig.source.name!r} reads live input and needs the wall clock (--clock wall)")
        self.rig = rig
        self.settings = settings
        self.recorder = recorder
        self.events = events or EpisodeEvents()
        self.display = display
        self.on_episode = on_episode
        self._next_index = recorder.next_index if recorder is not None else 0
        #: the summary so far (also readable after an exception ended ``run``)
        self.summary = SessionSummary()
        self.clock = clock or make_clock(settings.clock)
        if not rig.source_opened:
            rig.open_source(self.clock.now)
        rig.driver(self.clock)  # the planner process's start-up (~1 s) happens here, not in an episode

    def _run_one(self, spec: EpisodeSpec, sink: Any, progress: ProgressFn) -> EpisodeResult:
        from uttg_collect.pipeline.episode_loop import run_episode

        return run_episode(self.rig, spec, sink, self.events, progress, self.clock)

    def run(self) -> SessionSummary:
        summary = self.summary = SessionSummary()
        # the dataset (a FrameSink, or a RecorderProcess that renders, writes and displays in its process)
        sinks: list[Any] = [s for s in (self.recorder, self.display) if s is not None]
        sink = _Tee(sinks) if len(sinks) > 1 else (sinks[0] if sinks else None)
        retries = empty_in_a_row = 0
        fps = self.rig.config.fps
        tty = sys.stderr.isatty()
        while len(summary.saved) < self.settings.num_episodes:
            index = self._next_index
            spec = EpisodeSpec(
                index=index,
                seed=self.settings.seed + index,
                time_limit_s=self.settings.episode_time_s,
                scene_poses=self.rig.source.initial_scene(index),
            )
            self.events.clear()
            total = int(math.ceil(self.settings.episode_time_s * fps - 1e-9))
            bar: _Bar | _LogProgress
            if self.settings.progress and tty:
                bar = _Bar(index, total, summary)
            else:
                bar = _LogProgress(index, total, summary, enabled=self.settings.progress)
            try:
                result = self._run_one(spec, sink, bar.progress)
                bar.done(result.frames)
            finally:
                bar.close()
            summary.results.append(result)
            saved_as = self._finish(result, summary)
            if self.on_episode is not None:
                self.on_episode(result, saved_as)
            empty_in_a_row = empty_in_a_row + 1 if accepted_inputs(result) == 0 and not result.discard else 0
            if saved_as is None:
                retries = retries + 1 if not result.stop_session else retries
                if retries > self.settings.max_retries:
                    summary.stop_reason = f"{retries} episodes in a row were discarded"
                    break
            else:
                retries = 0
            if result.stop_session:
                summary.stop_reason = result.reason
                break
            if empty_in_a_row >= MAX_EMPTY_IN_A_ROW:
                summary.stop_reason = f"{empty_in_a_row} episodes in a row received no input"
                logger.error(
                    "%d episodes in a row received no input: stopping (is the sender running and "
                    "pointed at this host and port?)",
                    empty_in_a_row,
                )
                break
        return summary

    def _finish(self, result: EpisodeResult, summary: SessionSummary) -> int | None:
        """Save or discard the episode in the dataset; returns its dataset index when saved."""
        status = "success" if result.success else "no success"
        accepted = accepted_inputs(result)
        if accepted == 0 and not result.discard:
            summary.empty += 1
            received = len(result.log.inputs)
            dropped = {k: v for k, v in result.source_stats.items() if k.startswith("dropped") and v}
            logger.warning(
                "episode %d received NO valid input (%d sample(s) reached the pipeline, 0 accepted%s): %s",
                result.index,
                received,
                f"; source dropped {dropped}" if dropped else "",
                "saved anyway (--dataset.save_empty true)"
                if self.settings.save_empty
                else "not saved (--dataset.save_empty true keeps such episodes)",
            )
            if not self.settings.save_empty:
                summary.discarded += 1
                if self.recorder is not None:
                    self.recorder.discard_episode()
                return None
        if result.discard or result.frames == 0:
            summary.discarded += 1
            if self.recorder is not None:
                self.recorder.discard_episode()
            logger.info("episode %d discarded (%s)", result.index, result.reason)
            return None
        index = result.index
        if self.recorder is not None:
            meta = episode_meta(self.rig, result, self.settings.task, self.settings.labels)
            index = self.recorder.save_episode(meta, result.log.arrays())
        self._next_index = index + 1
        summary.saved.append(index)
        summary.successes += int(result.success)
        logger.info(
            "episode %d saved: %d frames, %s (reward %.0f), %s, %.1fx real time",
            index,
            result.frames,
            status,
            result.max_reward,
            result.reason,
            result.realtime_factor,
        )
        servo = servo_counters(result)
        if servo["command_underruns"] or servo["guard_acted"]:
            logger.warning(
                "episode %d: the planner fell behind on %d servo ticks (sent from its published plan) "
                "and the output guard held %d commands to the limits; see `uttg-evaluate dataset`",
                index,
                servo["command_underruns"],
                servo["guard_acted"],
            )
        return index


def accepted_inputs(result: EpisodeResult) -> int:
    """Inputs the follower accepted in the episode (clipped ones included); scripted samples count too."""
    accepted = result.follower_stats.get("accepted")
    if accepted is not None:
        return int(accepted)
    ok = (0, 1)  # STATUS_CODES accepted, clipped
    return sum(1 for status in result.log.push_status.values() if status in ok)


class _Bar:
    """tqdm progress bar of one episode (terminal only)."""

    def __init__(self, index: int, total: int, summary: SessionSummary) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=total, desc=f"episode {index}", unit="frame", leave=True, dynamic_ncols=True)
        self.summary = summary
        self.started = time.perf_counter()

    def progress(self, n: int, t: float, success: bool) -> None:
        bar = self.bar
        bar.update(n + 1 - bar.n)
        if n % 10 == 0:
            wall = time.perf_counter() - self.started
            ok = self.summary.successes + int(success)
            bar.set_postfix_str(
                f"{t / wall if wall > 0 else 0:.1f}x real time, success {ok}/{len(self.summary.saved) + 1}",
                refresh=False,
            )

    def done(self, frames: int) -> None:
        self.bar.total = max(frames, 1)
        self.bar.n = frames
        self.bar.refresh()

    def close(self) -> None:
        self.bar.close()


class _LogProgress:
    """Without a terminal: a log line every :data:`LOG_EVERY_S` seconds (the episode's end is logged anyway)."""

    def __init__(self, index: int, total: int, summary: SessionSummary, enabled: bool = True) -> None:
        self.index, self.total, self.enabled = index, total, enabled
        self.started = self.last = time.perf_counter()

    def progress(self, n: int, t: float, success: bool) -> None:
        if not self.enabled or n % 10:
            return
        now = time.perf_counter()
        if now - self.last >= LOG_EVERY_S:
            self.last = now
            wall = now - self.started
            logger.info(
                "episode %d: frame %d/%d, %.1fx real time%s",
                self.index,
                n + 1,
                self.total,
                t / wall if wall > 0 else 0.0,
                ", success so far" if success else "",
            )

    def done(self, frames: int) -> None:
        pass

    def close(self) -> None:
        pass
