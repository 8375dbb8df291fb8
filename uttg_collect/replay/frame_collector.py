"""A frame sink for replays: keeps measured state and applied action per frame, optionally writes an MP4."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from uttg_collect.pipeline.frames import Frame


class VideoWriter(Protocol):
    """What :class:`FrameCollector` writes images to (an ``envs.video.Mp4Writer``)."""

    def write(self, frame: np.ndarray) -> None: ...


class FrameCollector:
    """Collects ``Frame`` objects from the pipeline (or the playback loop); ``video`` gets ``camera``'s images."""

    def __init__(self, video: VideoWriter | None = None, camera: str | None = None) -> None:
        self.video = video  # an ``envs.video.Mp4Writer`` or None
        self.camera = camera
        self._states: list[np.ndarray] = []
        self._actions: list[np.ndarray] = []

    def add_frame(self, frame: Frame) -> None:
        self._states.append(np.asarray(frame.state, dtype=float))
        self._actions.append(np.asarray(frame.action, dtype=float))
        if self.video is not None and self.camera in frame.images:
            self.video.write(frame.images[self.camera])

    @property
    def frames(self) -> int:
        return len(self._states)

    def states(self) -> np.ndarray:
        """Measured joints ``(F, A)``."""
        return np.asarray(self._states, dtype=float).reshape(len(self._states), -1)

    def actions(self) -> np.ndarray:
        """Command in force at each frame ``(F, A)`` (after the sim's clipping)."""
        return np.asarray(self._actions, dtype=float).reshape(len(self._actions), -1)
