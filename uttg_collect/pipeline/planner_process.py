"""The :class:`~uttg_collect.pipeline.planner.Planner` in a child process on the wall clock, so planning never
holds the servo thread's GIL.

Why a process: a UTTG re-plan spends milliseconds inside numerical code that keeps the GIL, and so does a
PlaCo IK solve; in a thread of the servo's process that delays the servo's wake-ups by as much (measured:
p99 3 ms at 200 Hz, vs 0.1 ms without). Here the child owns the planner: targets and pose samples arrive through a
queue, what happened to each goes back (``results``), and the child samples the follower ``lookahead`` ticks
ahead of the wall clock into a shared-memory ring that the servo thread reads without locks (``tick(k)``). Each new plan is published as
coefficients on a :class:`~uttg_collect.pipeline.plan_board.PlanBoard` before the first ring command computed
from it, so a servo that finds no command (the planner stalled) continues the plan itself. When the child
finds itself behind, it never re-plans a tick the servo has passed: it resumes a lookahead later
(``Follower.skip_to``), and a re-plan that the servo could not take in time is undone
(``Follower.checkpoint``/``restore``). Both processes read the same
monotonic clock (``time.perf_counter`` is system-wide on Linux). One child serves a whole session; scripts
that use the wall clock need the usual ``if __name__ == "__main__":`` guard (the child is spawned).
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing as mp
import os
import queue
import signal
import time
from multiprocessing import shared_memory

import numpy as np

from uttg_collect.errors import UttgError
from uttg_collect.pipeline.plan_board import PlanBoard, board_size
from uttg_collect.pipeline.planner import SAMPLE_ERRORS, Planner, PlannerSpec
from uttg_collect.trajectory.compiled.warmup import load_kernels

logger = logging.getLogger(__name__)

SLOTS = 1024
#: how far ahead of the wall clock the planner computes each tick's command: absorbs slow plans [s]
LOOKAHEAD_S = 0.02
#: scheduling niceness of the planner process: the same as the servo's. At 5 it starved whenever other
#: processes kept both cores busy (load ~3.5 on 2 cores, 2026-12-17: the command lagged the operator by 200 ms
#: and came to rest between plans); the servo thread still wins its wake-ups, it sleeps almost all the time
NICE = 0


class PlannerProcessError(UttgError, RuntimeError):
    """The planner process died or did not answer; the message says what it reported."""


READY_TIMEOUT_S = 300.0


def _ring(shm: shared_memory.SharedMemory, width: int) -> np.ndarray:
    """Slot = (tick index, episode generation, q, qd, qdd): the servo's output guard needs the plan's velocity
    and acceleration; the generation keeps ticks the child computed for the previous episode, after the parent
    started a new one, from being read as the new episode's (same tick numbers on the same time base)."""
    return np.ndarray((SLOTS, 3 * width + 2), dtype=np.float64, buffer=shm.buf)


def _planner_main(shm_name: str, board_name: str, spec: PlannerSpec, lookahead: int, inbox, outbox) -> None:
    """Child entry point (see module docstring)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop (it sends "quit")
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if NICE:
        with contextlib.suppress(OSError):
            os.nice(NICE)
    shm = shared_memory.SharedMemory(name=shm_name)
    board_shm = shared_memory.SharedMemory(name=board_name)
    width = spec.limits.num_joints
    ring: np.ndarray | None = _ring(shm, width)
    board: PlanBoard | None = PlanBoard(board_shm.buf)
    assert ring is not None and board is not None
    dt = 1.0 / spec.rate_out
    planner = Planner(spec)  # first use imports and builds: not in an episode
    load_kernels()  # the compiled planner's first call loads (or compiles) its kernels: not in an episode
    active, epoch, k, version, generation = False, 0.0, 0, None, 0
    counters = {"skipped_ticks": 0, "late_plans": 0}
    parent = os.getppid()
    outbox.put(("ready",))

    def due() -> int:
        """The tick the servo is sending now."""
        return int((time.perf_counter() - epoch) / dt)

    try:
        while True:
            timeout = 1.0  # idle: look for a dead parent (SIGKILL) once a second
            if os.getppid() != parent:
                return
            follower = planner.follower
            if active and follower is not None:
                horizon = due() + lookahead
                while k <= horizon:
                    now_tick = due()
                    if k < now_tick:
                        # Behind: the servo continues the published plan on its own. Resume one lookahead
                        # later, so the next re-plan starts at a tick the servo has not reached by the time
                        # it is published (a plan that took over in the servo's past would not continue
                        # the commands it sent); the ticks between are the published plan's.
                        counters["skipped_ticks"] += now_tick + lookahead - k
                        k = now_tick + lookahead
                        follower.skip_to(k * dt)
                    try:
                        saved = follower.checkpoint()
                        q, qd, qdd = follower.state(k * dt)
                        if follower.plan_version != version:
                            plan = follower.plan()
                            if plan is not None:
                                # before the first command from it
                                published = board.publish(plan, k * dt, generation)
                                if board.settled_sent() >= k and board.accepted != published:
                                    # The servo decided tick k on its own before the plan was out (a stall
                                    # inside the re-plan): undo the re-plan, re-plan a lookahead later.
                                    follower.restore(saved)
                                    counters["late_plans"] += 1
                                    k = board.last_sent + 1 + lookahead
                                    follower.skip_to(k * dt)
                                    continue
                            version = follower.plan_version
                    except SAMPLE_ERRORS as err:
                        last_q = ring[(k - 1) % SLOTS, 2 : 2 + width].copy()
                        k = int(round(planner.restart_at_rest(err, k * dt, last_q, dt) / dt))
                        follower, version = planner.follower, None
                        assert follower is not None
                        continue
                    slot = ring[k % SLOTS]
                    slot[0] = -1  # incomplete while written
                    slot[2 : 2 + width], slot[2 + width : 2 + 2 * width], slot[2 + 2 * width :] = q, qd, qdd
                    slot[1] = generation
                    slot[0] = k  # written last: the slot is complete once its index matches
                    k += 1
                timeout = max(0.0, epoch + (k - lookahead) * dt - time.perf_counter())
            try:
                msg = inbox.get(timeout=timeout)
            except queue.Empty:
                continue
            kind = msg[0]
            if kind in ("push", "pose") and active:
                if planner.follower is None:  # it starts at this target: at a tick the servo has not reached
                    k = max(k, due() + lookahead)
                if kind == "pose":
                    _, row, stamp, poses, gripper = msg
                    planner.push_pose(row, stamp, poses, gripper, now=k * dt)
                else:
                    _, row, stamp, target = msg
                    planner.push(row, stamp, target, now=k * dt)
                for result in planner.results():
                    outbox.put(("push", *result))
            elif kind == "start":
                _, q0, epoch, t0, wait_for_target, generation = msg
                planner.start(t0, q0, wait_for_target)
                active, k, version = True, int(np.ceil(t0 / dt - 1e-9)), None
                counters = dict.fromkeys(counters, 0)
                outbox.put(("started",))  # results after this are the new episode's
            elif kind == "end":
                outbox.put(("ended", {**planner.summary(), **counters}))
                active = False
            elif kind == "quit":
                return
    except BaseException as err:  # noqa: BLE001 - reported to the parent, which ends the episode
        outbox.put(("error", f"{type(err).__name__}: {err}"))
    finally:
        ring = None  # release the view before the segment is closed
        board = None
        shm.close()
        board_shm.close()


class PlannerProcess:
    """Parent side, the interface of :class:`~uttg_collect.pipeline.planner.Planner`: ``start``, ``push``,
    ``tick(k)`` (never blocks: None when the child has not computed tick ``k``), ``results``, ``end``, ``close``."""

    def __init__(self, spec: PlannerSpec, lookahead_s: float = LOOKAHEAD_S) -> None:
        """``lookahead_s``: how far ahead of the wall clock commands are computed (at least one tick)."""
        lookahead = max(1, round(lookahead_s * spec.rate_out))
        ctx = mp.get_context("spawn")  # never fork a process that holds GL contexts and threads
        self.width = width = spec.limits.num_joints
        self._shm = shared_memory.SharedMemory(create=True, size=SLOTS * (3 * width + 2) * 8)
        self._ring = _ring(self._shm, width)
        self._ring[:, 0] = -1
        self._board_shm = shared_memory.SharedMemory(create=True, size=board_size())
        self.board = PlanBoard(self._board_shm.buf)
        self.board.clear()
        self._inbox, self._outbox = ctx.Queue(), ctx.Queue()
        self._proc = ctx.Process(
            target=_planner_main,
            name="uttg-planner",
            daemon=True,
            args=(self._shm.name, self._board_shm.name, spec, lookahead, self._inbox, self._outbox),
        )
        self._proc.start()
        self.error: str | None = None
        self._previous_episode = False
        self._generation = 0  # of the episode; the ring's and the board's entries carry it
        # ready = imported, built and the kernels loaded; a first-ever run compiles them (~15 s, more on a
        # loaded machine)
        self._expect("ready", timeout=READY_TIMEOUT_S)

    def _expect(self, kind: str, timeout: float) -> tuple:
        deadline = time.monotonic() + timeout
        while True:
            try:
                msg = self._outbox.get(timeout=max(0.01, deadline - time.monotonic()))
            except queue.Empty as err:
                raise PlannerProcessError(
                    f"the planner process did not answer {kind!r} within {timeout:g} s (alive: {self._proc.is_alive()})"
                ) from err
            if msg[0] == "error":
                raise PlannerProcessError(f"the planner process failed: {msg[1]}")
            if msg[0] == kind:
                return msg

    def start(self, t0: float, q0: np.ndarray, wait_for_target: bool = False, epoch: float = 0.0) -> None:
        """A new episode at time ``t0`` from ``q0`` (see :meth:`Planner.start`); tick ``k`` is due at
        ``epoch + k / rate_out`` (``perf_counter``). Never blocks: until the child has computed the first ticks,
        the servo rests at ``q0`` (``wait_first_ticks`` waits for them)."""
        self._generation += 1
        self._ring[:, 0] = -1
        self.board.clear(self._generation)
        self._previous_episode = True  # results until "started" belong to the previous episode
        self._inbox.put(
            ("start", np.asarray(q0, dtype=float), float(epoch), float(t0), bool(wait_for_target), self._generation)
        )

    def wait_first_ticks(self, timeout: float = 1.0) -> None:
        """Until the child has computed the first ticks of the episode (or ``timeout`` passed)."""
        deadline = time.monotonic() + timeout
        ring = self._ring
        while not np.any((ring[:, 0] >= 0) & (ring[:, 1] == self._generation)) and time.monotonic() < deadline:
            time.sleep(0.0002)

    def push(self, row: int, stamp: float, target: np.ndarray, now: float = 0.0) -> None:
        """A joint target (``now``: unused, the child knows which tick it is computing)."""
        self._inbox.put(("push", row, float(stamp), np.asarray(target, dtype=float)))

    def push_pose(
        self, row: int, stamp: float, poses: np.ndarray, gripper: np.ndarray | None, now: float = 0.0
    ) -> None:
        """A pose sample: IK in the child, then ``push``."""
        self._inbox.put(
            (
                "pose",
                row,
                float(stamp),
                np.asarray(poses, dtype=float),
                None if gripper is None else np.asarray(gripper, dtype=float),
            )
        )

    def tick(self, k: int, t: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Position, velocity, acceleration of tick ``k`` if the planner has written it (never blocks)."""
        slot = self._ring[k % SLOTS]
        if slot[0] != k or slot[1] != self._generation:
            return None
        values = slot[2:].copy()
        if slot[0] != k or slot[1] != self._generation:
            return None
        w = self.width
        return values[:w], values[w : 2 * w], values[2 * w :]

    @property
    def pid(self) -> int | None:
        return self._proc.pid

    def results(self) -> list[tuple]:
        """``(row, status, target, ik pos err mm, ik rot err deg, reason)`` of the pushes handled since the
        last call (``target`` only for pose samples, ``reason`` only for invalid ones)."""
        out: list[tuple] = []
        while True:
            try:
                msg = self._outbox.get_nowait()
            except queue.Empty:
                return out
            if msg[0] == "push" and not self._previous_episode:
                out.append(msg[1:])
            elif msg[0] == "started":
                self._previous_episode = False
            elif msg[0] == "error":
                self.error = msg[1]

    def end(self, timeout: float = 30.0) -> tuple[dict, list[tuple]]:
        """Stop sampling; returns the follower's counters and the push results still in flight."""
        self._inbox.put(("end",))
        late: list[tuple] = []
        deadline = time.monotonic() + timeout
        while True:
            try:
                msg = self._outbox.get(timeout=max(0.01, deadline - time.monotonic()))
            except queue.Empty as err:
                raise PlannerProcessError("the planner process did not end the episode") from err
            if msg[0] == "push" and not self._previous_episode:
                late.append(msg[1:])
            elif msg[0] == "started":
                self._previous_episode = False
            elif msg[0] == "error":
                raise PlannerProcessError(f"the planner process failed: {msg[1]}")
            elif msg[0] == "ended":
                return msg[1], late

    @property
    def alive(self) -> bool:
        return self._proc.is_alive()

    def close(self) -> None:
        try:
            if self._proc.is_alive():
                self._inbox.put(("quit",))
                self._proc.join(timeout=5.0)
            if self._proc.is_alive():
                self._proc.terminate()
                self._proc.join(timeout=2.0)
        finally:
            del self._ring
            del self.board
            for shm in (self._shm, self._board_shm):
                shm.close()
                shm.unlink()
