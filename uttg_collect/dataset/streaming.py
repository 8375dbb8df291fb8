"""LeRobotDataset with a streaming video encoder that never drops a frame.

LeRobot's ``StreamingVideoEncoder`` encodes frames on a thread while recording (no PNG round trip, which is
what makes one 640x480 camera at 50 fps record faster than real time on 2 cores), but when its queue is full
for 0.1 s it drops the frame with a warning. A dropped frame would silently shift every later image against
its state and action, so here a full queue blocks the recorder instead (back-pressure); on the simulated
clock that only slows the run down, and the live recorder thread is decoupled from the servo thread anyway.
"""

from __future__ import annotations

import queue

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.datasets.video_utils import StreamingVideoEncoder

from uttg_collect.errors import UttgError


class VideoEncodingError(UttgError, RuntimeError):
    """The encoder thread of a camera died; the message carries its error."""


class BlockingStreamingEncoder(StreamingVideoEncoder):
    """``StreamingVideoEncoder`` whose ``feed_frame`` waits for queue space instead of dropping."""

    def feed_frame(self, video_key: str, image: np.ndarray) -> None:
        # Written against lerobot 0.6.1's StreamingVideoEncoder internals (pinned in pyproject).
        if not self._episode_active:
            raise RuntimeError("No active episode. Call start_episode() first.")
        thread = self._threads[video_key]
        frames = self._frame_queues[video_key]
        frame = image.copy()
        while True:
            if not thread.is_alive():
                try:
                    status, message = self._result_queues[video_key].get_nowait()
                except queue.Empty:
                    status, message = "error", "thread exited"
                raise VideoEncodingError(f"video encoder for {video_key} stopped ({status}: {message})")
            try:
                frames.put(frame, timeout=0.5)
                return
            except queue.Full:
                continue


class UttgLeRobotDataset(LeRobotDataset):
    """``LeRobotDataset`` that builds :class:`BlockingStreamingEncoder` for ``streaming_encoding=True``."""

    @staticmethod
    def _build_streaming_encoder(fps, rgb_encoder, depth_encoder, encoder_queue_maxsize, encoder_threads):
        return BlockingStreamingEncoder(
            fps=fps,
            rgb_encoder=rgb_encoder,
            depth_encoder=depth_encoder,
            queue_maxsize=encoder_queue_maxsize,
            encoder_threads=encoder_threads,
        )
