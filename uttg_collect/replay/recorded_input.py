"""The raw operator input of a recorded episode, played back as a source into the recording pipeline.

Every stored sample comes back with its own stamp and arrival time (pipeline clock), joints or TCP poses +
grippers as the operator sent them, so the pipeline redoes IK, prediction and trajectory generation exactly
as during recording: with the recorded method and rate the episode is reproduced, with another method or
rate it shows what the same demonstration would have become. ``--rate-in`` re-samples the stream as a device
polled at that rate would have delivered it (the newest sample at each poll, with that sample's delay).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from uttg_collect.replay.records import EpisodeRecord
from uttg_collect.sources.base import Sample, Source, SourceConfigError, SourceContext


@dataclass(frozen=True)
class InputRows:
    kind: str  # "joints" or "poses"
    stamps: np.ndarray  # (N,) pipeline clock [s]
    arrivals: np.ndarray  # (N,) [s]
    q: np.ndarray | None = None  # (N, A)
    poses: np.ndarray | None = None  # (N, E, 4, 4)
    gripper: np.ndarray | None = None  # (N, G)

    def __len__(self) -> int:
        return len(self.stamps)

    def take(self, index: np.ndarray) -> InputRows:
        def pick(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else a[index]

        return replace(
            self,
            stamps=self.stamps[index],
            arrivals=self.arrivals[index],
            q=pick(self.q),
            poses=pick(self.poses),
            gripper=pick(self.gripper),
        )


def recorded_rows(record: EpisodeRecord) -> InputRows:
    """All stored input samples of ``record`` (``MissingFieldError`` when it has none)."""
    record.require_input()
    a = record.arrays
    kind = record.input_kind or "joints"
    poses = kind == "poses"
    rows = InputRows(
        kind,
        np.asarray(a["input_stamp"], float),
        np.asarray(a["input_arrival"], float),
        q=None if poses else np.asarray(a["input_q"], float),
        poses=np.asarray(a["input_pose"], float) if poses else None,
        gripper=np.asarray(a["input_gripper"], float) if poses and "input_gripper" in a else None,
    )
    return rows.take(np.argsort(rows.stamps, kind="stable"))


def resample_rows(rows: InputRows, rate_hz: float) -> InputRows:
    """The stream as a device polled at ``rate_hz`` would deliver it (see module docstring)."""
    if not rate_hz > 0:
        raise ValueError(f"input rate must be > 0 Hz, got {rate_hz}")
    if len(rows) == 0:
        return rows
    polls = np.arange(rows.stamps[0], rows.stamps[-1] + 1e-9, 1.0 / rate_hz)
    index = np.searchsorted(rows.stamps, polls + 1e-9, side="right") - 1
    keep = index >= 0
    polls, index = polls[keep], index[keep]
    delays = rows.arrivals - rows.stamps
    picked = rows.take(index)
    return replace(picked, stamps=polls, arrivals=polls + delays[index])


class RecordedInputSource(Source):
    """Plays :class:`InputRows` (see module docstring); ``finishes`` when the recorded source did."""

    name = "recorded_input"

    def __init__(
        self, rows: InputRows, nominal_rate: float, finishes: bool, scene_poses: dict[str, np.ndarray] | None = None
    ) -> None:
        super().__init__()
        if not nominal_rate > 0:
            raise SourceConfigError(f"input rate must be > 0 Hz, got {nominal_rate}")
        self.kind = rows.kind
        order = np.argsort(rows.arrivals, kind="stable")
        self.rows = rows.take(order)
        self._rate = float(nominal_rate)
        self._finishes = finishes
        self._scene = scene_poses
        self._next = 0

    @property
    def nominal_rate(self) -> float:
        return self._rate

    def open(self, context: SourceContext) -> None:
        super().open(context)
        rows = self.rows
        if rows.q is not None and rows.q.shape[1:] != (len(context.action_names),):
            raise SourceConfigError(
                f"recorded joint input has {rows.q.shape[1:]} values per sample, the robot "
                f"expects {len(context.action_names)}; replay it on the robot it was recorded on"
            )
        if rows.poses is not None and rows.poses.shape[1] != context.num_end_effectors:
            raise SourceConfigError(
                f"recorded pose input has {rows.poses.shape[1]} end effector(s), the robot has "
                f"{context.num_end_effectors}; replay it on the robot it was recorded on"
            )

    def initial_scene(self, episode_index: int) -> dict[str, np.ndarray] | None:
        return self._scene

    def start_episode(self, episode: object) -> None:
        self._next = 0
        self.stats = {"samples": 0}

    def poll(self, now: float) -> list[Sample]:
        out = []
        rows = self.rows
        while self._next < len(rows) and rows.arrivals[self._next] <= now + 1e-9:
            i = self._next
            if rows.q is not None:
                sample = Sample(t=float(rows.stamps[i]), t_arrival=float(rows.arrivals[i]), q=rows.q[i].copy(), seq=i)
            else:
                assert rows.poses is not None  # the rows hold joints or poses
                grip = None if rows.gripper is None else rows.gripper[i].copy()
                sample = Sample(
                    t=float(rows.stamps[i]),
                    t_arrival=float(rows.arrivals[i]),
                    poses=rows.poses[i].copy(),
                    gripper=grip,
                    seq=i,
                )
            out.append(sample)
            self._next += 1
        self.count("samples", len(out))
        return out

    def finished(self) -> bool:
        return self._finishes and self._next >= len(self.rows)

    def describe(self) -> dict:
        info = super().describe()
        info.update(samples=len(self.rows))
        return info
