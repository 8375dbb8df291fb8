"""Decode one episode's segment of a camera video (PyAV) to prove it is intact and has every frame.

A video that opens may still be truncated or damaged mid-stream; LeRobot would fail only when a training
loader reaches the bad frame. Decoding the segment once, here, finds that before anyone trains.
"""

from __future__ import annotations

from pathlib import Path

from uttg_collect.replay.dataset import VideoSegment
from uttg_collect.replay.errors import EpisodeReadError


def count_segment_frames(root: Path, segment: VideoSegment, fps: float, episode: int) -> int:
    """Frames decoded in ``[from_s, to_s)``; :class:`EpisodeReadError` when the file cannot be decoded."""
    import av

    path = Path(root) / segment.path
    if not path.is_file():
        raise EpisodeReadError(episode, segment.path, f"video of {segment.key} is missing")
    half = 0.5 / fps
    count = 0
    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                raise EpisodeReadError(episode, segment.path, "has no video stream")
            stream = container.streams.video[0]
            if segment.from_s > half and stream.time_base is not None:
                container.seek(int(segment.from_s / stream.time_base), stream=stream, backward=True)
            for frame in container.decode(stream):
                t = float(frame.time) if frame.time is not None else count / fps
                if t < segment.from_s - half:
                    continue
                if t >= segment.to_s - half:
                    break
                count += 1
    except EpisodeReadError:
        raise
    except (av.error.FFmpegError, OSError, ValueError) as err:
        raise EpisodeReadError(
            episode,
            segment.path,
            f"video of {segment.key} cannot be decoded ({type(err).__name__}: {err}) after {count} frame(s)",
        ) from err
    return count
