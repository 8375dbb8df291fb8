"""Render and store dataset frames on a thread of their own, in order, from snapshots of the scene.

The control loop only copies ``qpos`` at each frame instant (microseconds); this thread rebuilds the scene
from it in a private ``MjData``, renders the cameras (its own GL contexts) and hands the frame to the sink
(dataset writer, viewer). MuJoCo's renderer and the video encoder run in C, so on two cores rendering and
encoding overlap the control loop instead of adding to it. Frames are never dropped: on the simulated clock
a bounded queue makes the loop wait (the output stays deterministic), on the wall clock the queue is
unbounded so the servo thread never waits.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from uttg_collect.pipeline.frames import Frame, FrameRenderer, FrameSink

if TYPE_CHECKING:
    from uttg_collect.envs.rendering import RenderConfig

logger = logging.getLogger(__name__)


@dataclass
class FrameSnapshot:
    index: int
    t: float
    qpos: np.ndarray  # full MjData.qpos at the frame instant
    state: np.ndarray  # measured joints (A,)
    action: np.ndarray  # command in force (A,)


class FramePipe:
    """``put`` snapshots, ``close`` to finish; errors of the thread re-raise in ``put``/``close``."""

    def __init__(
        self,
        model: mujoco.MjModel,
        cameras: Sequence[str],
        render_config: RenderConfig | None,
        sink: FrameSink | None,
        on_frame=None,
        maxsize: int = 0,
    ) -> None:
        self.model = model
        self.cameras = tuple(cameras)
        self.render_config = render_config
        self.sink = sink
        self.on_frame = on_frame
        self._queue: queue.Queue[FrameSnapshot | None] = queue.Queue(maxsize=maxsize)
        self._thread = threading.Thread(target=self._run, name="uttg-frames", daemon=True)
        self.error: BaseException | None = None
        self.frames = 0
        self._ready = threading.Event()
        self._thread.start()
        # GL context creation and the first render (shader compilation) take tens of milliseconds and hold the
        # GIL in places: get them done before any clock starts.
        self._ready.wait(timeout=60.0)
        if self.error is not None:
            raise self.error

    def _run(self) -> None:
        renderer = FrameRenderer(self.model, self.cameras, self.render_config)
        data = mujoco.MjData(self.model)
        try:
            try:
                if self.cameras:
                    mujoco.mj_forward(self.model, data)
                    renderer.render(data)
            except BaseException as err:  # noqa: BLE001 - e.g. no OpenGL: raised by the constructor
                self.error = err
                return
            finally:
                self._ready.set()
            while True:
                item = self._queue.get()
                if item is None:
                    return
                if self.error is not None:
                    continue  # drain after a failure so put() never blocks forever
                try:
                    images = {}
                    if self.cameras:
                        data.qpos[:] = item.qpos
                        mujoco.mj_forward(self.model, data)
                        images = renderer.render(data)
                    if self.sink is not None:
                        self.sink.add_frame(Frame(item.index, item.t, item.state, item.action, images))
                    self.frames = item.index + 1
                    if self.on_frame is not None:
                        self.on_frame(item.index, item.t)
                except BaseException as err:  # surfaced to the loop through put()/close()
                    self.error = err
                    logger.debug("frame thread failed", exc_info=True)
        finally:
            renderer.close()

    def put(self, snapshot: FrameSnapshot) -> None:
        if self.error is not None:
            raise self.error
        self._queue.put(snapshot)

    def close(self) -> None:
        """Wait for every queued frame; re-raise the thread's error, if any."""
        self._queue.put(None)
        self._thread.join()
        if self.error is not None:
            raise self.error
