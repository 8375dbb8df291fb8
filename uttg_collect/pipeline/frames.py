"""Dataset frames: sampled at the dataset's own fps, whatever the input and output rates are.

Frame ``n`` is taken at ``t = n / fps``: the measured joints and camera images of the scene at that instant,
and the command in force then (the one sent at the last output tick at or before ``t``).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:
    from uttg_collect.envs.rendering import CameraRig, RenderConfig

#: frames whose time is within this of an output tick belong to that tick (float rounding of n / fps)
EPS = 1e-9


@dataclass
class Frame:
    index: int
    t: float
    state: np.ndarray  # (A,) measured joints
    action: np.ndarray  # (A,) command in force at t
    images: dict[str, np.ndarray] = field(default_factory=dict)  # camera -> (H, W, 3) uint8


class FrameSink(Protocol):
    """Where frames go: the dataset writer, a viewer, a test list."""

    def add_frame(self, frame: Frame) -> None: ...


class EpisodeRecorder(Protocol):
    """A dataset the recording session saves episodes into: in this process (``DatasetRecorder``, a
    :class:`FrameSink`) or in a recorder process (``RecorderProcess``, which renders and writes frames there
    from the loop's snapshots)."""

    #: dataset index the next saved episode gets
    next_index: int

    def save_episode(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> int: ...

    def discard_episode(self) -> None: ...

    def record_session(self, session: dict[str, Any]) -> None: ...


class FrameSchedule:
    """Frame times ``n / fps``; ``due(t_end)`` yields the frames strictly before ``t_end``."""

    def __init__(self, fps: float, max_frames: int | None = None) -> None:
        if fps <= 0:
            raise ValueError(f"dataset fps must be > 0, got {fps}")
        self.fps = float(fps)
        self.max_frames = max_frames
        self.next_index = 0

    def time_of(self, n: int) -> float:
        return n / self.fps

    def due(self, t_end: float) -> Iterator[tuple[int, float]]:
        while self.max_frames is None or self.next_index < self.max_frames:
            t = self.time_of(self.next_index)
            if t >= t_end - EPS:
                return
            n = self.next_index
            self.next_index += 1
            yield n, t


class FrameRenderer:
    """Camera images of an ``MjData`` (the env's, or a snapshot of it) from a rig on the env's model.

    The rig is created on first use so that its GL contexts belong to the thread that renders.
    """

    def __init__(self, model: Any, cameras: Sequence[str], config: RenderConfig | None = None) -> None:
        self.model = model
        self.cameras = tuple(cameras)
        self.config = config
        self._rig: CameraRig | None = None

    def render(self, data: object) -> dict[str, np.ndarray]:
        if not self.cameras:
            return {}
        if self._rig is None:
            from uttg_collect.envs.rendering import CameraRig

            self._rig = CameraRig(self.model, self.cameras, self.config)
        return self._rig.render(data)

    def close(self) -> None:
        if self._rig is not None:
            self._rig.close()
            self._rig = None


class ListSink:
    """Keeps frames in memory (tests, benchmarks)."""

    def __init__(self) -> None:
        self.frames: list[Frame] = []

    def add_frame(self, frame: Frame) -> None:
        self.frames.append(frame)
