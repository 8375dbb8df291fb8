"""MP4 writing with PyAV (bundled FFmpeg, no system ffmpeg needed), for episode videos of the sims."""

from __future__ import annotations

import logging
from fractions import Fraction
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

if TYPE_CHECKING:
    from av.container import OutputContainer
    from av.video.stream import VideoStream

logger = logging.getLogger(__name__)


class Mp4Writer:
    """H.264 (yuv420p) MP4 of RGB frames at a fixed frame rate; use as a context manager."""

    def __init__(self, path: str | Path, fps: float, codec: str = "libx264", crf: int = 23) -> None:
        import av  # heavy; only needed when a video is asked for

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fps = Fraction(fps).limit_denominator(1000)
        container = av.open(str(self.path), mode="w")
        self._container: OutputContainer | None = container
        # a video codec by contract (PyAV types an arbitrary codec name as video, audio or subtitle)
        self._stream = cast("VideoStream", container.add_stream(codec, rate=self.fps))
        self._stream.pix_fmt = "yuv420p"
        self._stream.options = {"crf": str(crf)}
        self._size: tuple[int, int] | None = None
        self.frames = 0

    def write(self, frame: np.ndarray) -> None:
        """Append one ``(H, W, 3)`` uint8 RGB frame (H and W even; every frame the same size)."""
        import av

        if self._container is None:
            raise ValueError(f"{self.path} is closed")
        if frame.ndim != 3 or frame.shape[2] != 3:
            raise ValueError(f"expected an (H, W, 3) RGB frame, got shape {frame.shape}")
        height, width = frame.shape[:2]
        if self._size is None:
            if height % 2 or width % 2:
                raise ValueError(f"H.264 needs even frame sizes, got {width}x{height}")
            self._stream.width, self._stream.height = width, height
            self._size = (height, width)
        elif self._size != (height, width):
            raise ValueError(f"frame size changed from {self._size} to {(height, width)}")
        video_frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(frame, dtype=np.uint8), format="rgb24")
        for packet in self._stream.encode(video_frame):
            self._container.mux(packet)
        self.frames += 1

    def close(self) -> None:
        if self._container is None:
            return
        if self._size is not None:
            for packet in self._stream.encode():
                self._container.mux(packet)
        self._container.close()
        self._container = None
        logger.info("wrote %s (%d frames at %s fps)", self.path, self.frames, self.fps)

    def __enter__(self) -> Mp4Writer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
