"""Rendering and dataset writing in a child process, for the wall clock.

Why a process: MuJoCo's renderer and LeRobot's frame handling keep the GIL for milliseconds per frame; in
the servo's process that shows up as tick lateness (measured: p99 ~4 ms at 200 Hz with one 640x480 camera,
vs ~0.1 ms without). The child builds its own copy of the env's model, rebuilds each frame from the ``qpos``
snapshot the servo took, renders it and writes it through a :class:`~uttg_collect.dataset.writer.DatasetRecorder`
it owns (so crash safety is the same as in-process). The parent only writes small snapshots into a
shared-memory ring (no pickling, no feeder thread: a ``multiprocessing.Queue`` per frame alone costs the servo
~1 ms at p99); control messages (flush, save, discard) go through a queue.

The parent-side object offers the dataset recorder's interface (``next_index``, ``save_episode``,
``discard_episode``, ``record_session``, ``close``) plus the frame-pipe interface the live loop uses
(``put``, ``flush``, ``error``). The child ignores SIGINT/SIGTERM (the parent decides when to stop) and exits
when the parent goes away. Scripts that use the wall clock need the usual ``if __name__ == "__main__":``.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing as mp
import os
import queue
import signal
import time
from collections.abc import Sequence
from multiprocessing import shared_memory

import numpy as np

from uttg_collect.dataset import errors as dataset_errors

logger = logging.getLogger(__name__)

#: scheduling niceness of the recorder process (rendering and encoding use most of a core)
NICE = 10
#: snapshot slots in the shared ring (80 s at 50 fps): how far the recorder may fall behind
SLOTS = 4096


def _slots_view(shm: shared_memory.SharedMemory, width: int) -> tuple[np.ndarray, np.ndarray]:
    """``(ring (SLOTS, width), progress (1,))``: snapshot slots and the child's next sequence number."""
    ring: np.ndarray = np.ndarray((SLOTS, width), dtype=np.float64, buffer=shm.buf)
    progress: np.ndarray = np.ndarray((1,), dtype=np.float64, buffer=shm.buf, offset=SLOTS * width * 8)
    return ring, progress


def _child(
    env_name: str,
    cameras: Sequence[str],
    render_config,
    spec,
    resume: bool,
    display_names,
    shm_name: str,
    nq: int,
    inbox,
    outbox,
) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    with contextlib.suppress(OSError):
        os.nice(NICE)  # a background consumer with an unbounded queue: the servo's process goes first
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s (recorder process): %(message)s")
    logging.getLogger("libav").setLevel(logging.ERROR)
    try:
        import mujoco

        import uttg_collect.envs  # noqa: F401  (headless GL before mujoco renders)
        from uttg_collect.dataset.writer import DatasetRecorder
        from uttg_collect.envs import make_env
        from uttg_collect.pipeline.display import make_display
        from uttg_collect.pipeline.frames import Frame, FrameRenderer

        env = make_env(env_name)
        renderer = FrameRenderer(env.model, cameras, render_config)
        data = mujoco.MjData(env.model)
        recorder = DatasetRecorder(spec, resume=resume)
        display = make_display(display_names is not None, tuple(display_names or ()))
    except BaseException as err:  # noqa: BLE001 - the parent re-raises it
        outbox.put(("error", type(err).__name__, str(err)))
        return
    shm = shared_memory.SharedMemory(name=shm_name)
    width = 3 + nq + 2 * len(spec.action_names)
    ring, progress = _slots_view(shm, width)
    a = len(spec.action_names)
    outbox.put(("ready", recorder.next_index))
    parent, frames, failed, next_seq = os.getppid(), 0, None, 0

    def take_frames(until: float = float("inf")) -> None:
        nonlocal frames, failed, next_seq
        while next_seq < until:
            slot = ring[next_seq % SLOTS]
            if slot[0] != next_seq:
                return
            index, t = int(slot[1]), float(slot[2])
            qpos, state, action = slot[3 : 3 + nq].copy(), slot[3 + nq : 3 + nq + a].copy(), slot[3 + nq + a :].copy()
            next_seq += 1
            progress[0] = next_seq
            if failed is not None:
                continue
            try:
                images = {}
                if cameras:
                    data.qpos[:] = qpos
                    mujoco.mj_forward(env.model, data)
                    images = renderer.render(data)
                frame = Frame(index, t, state, action, images)
                recorder.add_frame(frame)
                if display is not None:
                    display.add_frame(frame)
                frames = index + 1
            except BaseException as err:  # noqa: BLE001 - reported at the next flush
                failed = f"{type(err).__name__}: {err}"

    try:
        while True:
            take_frames()
            try:
                msg = inbox.get(timeout=0.002)
            except queue.Empty:
                if os.getppid() != parent:
                    return  # the parent died (SIGKILL): stop; saved episodes are committed already
                continue
            kind = msg[0]
            try:
                if kind == "flush":
                    take_frames(until=msg[1])
                    while next_seq < msg[1]:  # the last slots may still be in flight
                        time.sleep(0.001)
                        take_frames(until=msg[1])
                    outbox.put(("flushed", frames, failed))
                    frames, failed = 0, None
                elif kind == "save":
                    outbox.put(("saved", recorder.save_episode(msg[1], msg[2])))
                elif kind == "discard":
                    recorder.discard_episode()
                    frames, failed = 0, None
                    outbox.put(("discarded",))
                elif kind == "session":
                    recorder.record_session(msg[1])
                    outbox.put(("recorded",))
                elif kind == "close":
                    recorder.close()
                    outbox.put(("closed",))
                    return
            except BaseException as err:  # noqa: BLE001 - reported; a write error ends the session upstream
                outbox.put(("error", type(err).__name__, str(err)))
    finally:
        ring = progress = None  # type: ignore[assignment]  # release the views before the segment is closed
        shm.close()
        renderer.close()
        env.close()


class RecorderProcess:
    """Parent side (see module docstring)."""

    def __init__(
        self,
        env_name: str,
        cameras: Sequence[str],
        render_config,
        spec,
        resume: bool = False,
        display_names: Sequence[str] | None = None,
        nq: int | None = None,
        timeout: float = 120.0,
    ) -> None:
        """``nq``: the env model's ``qpos`` size (read from the env when not given)."""
        if nq is None:
            from uttg_collect.envs import make_env

            with make_env(env_name) as env:
                nq = int(env.model.nq)
        ctx = mp.get_context("spawn")
        self.spec = spec
        self.root = spec.root
        self._nq, self._a = int(nq), len(spec.action_names)
        width = 3 + self._nq + 2 * self._a
        self._shm = shared_memory.SharedMemory(create=True, size=(SLOTS * width + 1) * 8)
        self._ring, self._progress = _slots_view(self._shm, width)
        self._ring[:, 0] = -1
        self._progress[0] = 0
        self._seq = 0
        self._episode_start = 0
        self._inbox, self._outbox = ctx.Queue(), ctx.Queue()
        self._proc = ctx.Process(
            target=_child,
            name="uttg-recorder",
            daemon=True,
            args=(
                env_name,
                tuple(cameras),
                render_config,
                spec,
                resume,
                None if display_names is None else tuple(display_names),
                self._shm.name,
                self._nq,
                self._inbox,
                self._outbox,
            ),
        )
        self._proc.start()
        self.next_index = int(self._reply("ready", timeout)[1])
        self.frames = 0
        self.error: BaseException | None = None
        self._closed = False

    def _reply(self, kind: str, timeout: float = 600.0) -> tuple:
        deadline = time.monotonic() + timeout
        while True:
            try:
                msg = self._outbox.get(timeout=min(1.0, max(0.01, deadline - time.monotonic())))
            except queue.Empty as err:
                if not self._proc.is_alive():
                    raise dataset_errors.DatasetError(
                        f"the recorder process for {self.root} exited (code {self._proc.exitcode})"
                    ) from err
                if time.monotonic() > deadline:
                    raise dataset_errors.DatasetError(f"the recorder process for {self.root} did not answer") from err
                continue
            if msg[0] == "error":
                error_class = getattr(dataset_errors, msg[1], None)
                if isinstance(error_class, type) and issubclass(error_class, Exception):
                    raise error_class(msg[2])
                raise dataset_errors.DatasetError(f"recorder process: {msg[1]}: {msg[2]}")
            if msg[0] == kind:
                return msg

    # ---- frame pipe (live loop) -------------------------------------------------------------------
    def put(self, snapshot) -> None:
        """Queue a snapshot in the shared ring (no pickling, no lock): microseconds on the servo thread."""
        if self._seq - int(self._progress[0]) >= SLOTS:
            self.error = dataset_errors.DatasetWriteError(
                f"the recorder process for {self.root} fell {SLOTS} frames behind; frames were lost"
            )
            return
        slot = self._ring[self._seq % SLOTS]
        slot[1], slot[2] = snapshot.index, snapshot.t
        slot[3 : 3 + self._nq] = snapshot.qpos
        slot[3 + self._nq : 3 + self._nq + self._a] = snapshot.state
        slot[3 + self._nq + self._a :] = snapshot.action
        slot[0] = self._seq  # last: the slot is complete once its sequence number is there
        self._seq += 1
        self.frames = snapshot.index + 1

    def flush(self) -> int:
        """Wait until every queued frame is written; returns the episode's frame count."""
        self._inbox.put(("flush", self._seq))
        _, frames, failed = self._reply("flushed")
        if failed:
            self.error = dataset_errors.DatasetWriteError(f"writing frames to {self.root} failed: {failed}")
        self.frames = frames
        return frames

    # ---- dataset recorder interface (session) --------------------------------------------------------
    def save_episode(self, meta: dict, arrays: dict) -> int:
        self._inbox.put(("save", meta, arrays))
        index = int(self._reply("saved")[1])
        self.next_index = index + 1
        return index

    def discard_episode(self) -> None:
        self._inbox.put(("discard",))
        self._reply("discarded")

    def record_session(self, session: dict) -> None:
        self._inbox.put(("session", session))
        self._reply("recorded")

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            if self._proc.is_alive():
                self._inbox.put(("close",))
                self._reply("closed")
        finally:
            self._proc.join(timeout=30.0)
            if self._proc.is_alive():
                self._proc.terminate()
            del self._ring, self._progress
            self._shm.close()
            self._shm.unlink()
