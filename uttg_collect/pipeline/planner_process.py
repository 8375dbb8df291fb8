"""The follower (and the IK of pose samples) in a child process on the wall clock, so planning never holds
the servo thread's GIL.

Why a process: a UTTG re-plan spends milliseconds inside numerical code that keeps the GIL, and so does a
PlaCo IK solve; in a thread of the servo's process that delays the servo's wake-ups by as much (measured:
p99 3 ms at 200 Hz, vs 0.1 ms without). Here the child owns the follower: targets (or pose samples, solved by
the same :class:`~uttg_collect.pipeline.input_stage.PoseSolver`) arrive through a queue, what happened to each
goes back (``results``), and the child samples ``state()`` ``lookahead`` ticks ahead of the wall clock into a
shared-memory ring that the servo thread reads without locks (``command(k)``). Each new plan is published as
coefficients on a :class:`~uttg_collect.pipeline.plan_board.PlanBoard` before the first ring command computed
from it, so a servo that finds no command (the planner stalled) continues the plan itself. When the child
finds itself behind, it never re-plans a tick the servo has passed: it resumes a lookahead later
(``Follower.skip_to``), and a re-plan that the servo could not take in time is undone
(``Follower.checkpoint``/``restore``). One bad sample (IK overflow, NaN) is counted and skipped; a failing
re-plan lets the published plan finish at rest and starts a new follower there. Both processes read the same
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
from collections.abc import Sequence
from multiprocessing import shared_memory

import numpy as np

from uttg_collect.errors import UttgError
from uttg_collect.pipeline.plan_board import PlanBoard, board_size

logger = logging.getLogger(__name__)

SLOTS = 1024
#: scheduling niceness of the planner process
NICE = 5


class PlannerProcessError(UttgError, RuntimeError):
    """The planner process died or did not answer; the message says what it reported."""


def _ring(shm: shared_memory.SharedMemory, width: int) -> np.ndarray:
    """Slot = (tick index, q, qd, qdd): the servo's output guard needs the plan's velocity and acceleration."""
    return np.ndarray((SLOTS, 3 * width + 1), dtype=np.float64, buffer=shm.buf)


def _make_solver(ik: dict | None, rate_in: float):
    if ik is None:
        return None
    from uttg_collect.kinematics import load_robot
    from uttg_collect.kinematics.ik import PoseIK
    from uttg_collect.pipeline.input_stage import PoseSolver

    return PoseSolver(PoseIK(load_robot(ik["robot"]), dt=1.0 / rate_in, posture_weight=ik.get("posture_weight")),
                      1.0 / rate_in)


#: what one bad sample can raise inside IK or the follower; anything else is a bug and ends the episode
SAMPLE_ERRORS = (ValueError, ArithmeticError, np.linalg.LinAlgError)


def _planner_main(shm_name: str, board_name: str, width: int, spec: str, limits, groups, rate_in: float,
                  rate_out: float, lookahead: int, ik: dict | None, inbox, outbox) -> None:
    """Child entry point (see module docstring)."""
    from uttg_collect.methods import make_follower
    from uttg_collect.pipeline.episode import follower_summary
    from uttg_collect.pipeline.plan_board import PlanBoard
    from uttg_collect.trajectory.piecewise import end_time, evaluate_state

    solver = _make_solver(ik, rate_in)

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop (it sends "quit")
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    with contextlib.suppress(OSError):
        os.nice(NICE)  # its lookahead absorbs delays; the servo thread must win the CPU when it wakes
    shm = shared_memory.SharedMemory(name=shm_name)
    board_shm = shared_memory.SharedMemory(name=board_name)
    ring = _ring(shm, width)
    board = PlanBoard(board_shm.buf)
    dt = 1.0 / rate_out
    follower, epoch, k, version = None, 0.0, 0, None
    counters = {"skipped_ticks": 0, "late_plans": 0, "sample_errors": 0, "plan_errors": 0}
    parent = os.getppid()
    make_follower(spec, limits, rate_in, rate_out, groups=groups)  # first use imports and builds: not in an episode
    outbox.put(("ready",))

    def restart_at_rest(err: BaseException) -> None:
        """The follower failed: the servo finishes the published plan to its rest; a new follower starts there."""
        nonlocal follower, k, version
        counters["plan_errors"] += 1
        logger.warning("planner: re-plan failed (%s: %s); the command finishes its plan and restarts from rest",
                       type(err).__name__, err)
        plan = follower.plan() if follower is not None else None
        rest_t = max(end_time(plan), k * dt) if plan else k * dt
        rest_q = evaluate_state(plan, rest_t, width)[0] if plan else ring[(k - 1) % SLOTS, 1 : 1 + width].copy()
        follower = make_follower(spec, limits, rate_in, rate_out, groups=groups)
        follower.reset(rest_t, rest_q)
        k, version = int(np.ceil(rest_t / dt - 1e-9)), None

    try:
        while True:
            timeout = 1.0  # idle: look for a dead parent (SIGKILL) once a second
            if os.getppid() != parent:
                return
            if follower is not None:
                now_tick = int((time.perf_counter() - epoch) / dt)
                horizon = now_tick + lookahead
                while k <= horizon:
                    due = int((time.perf_counter() - epoch) / dt)  # the tick the servo is sending now
                    if k < due:
                        # Behind: the servo continues the published plan on its own. Resume one lookahead
                        # later, so the next re-plan starts at a tick the servo has not reached by the time
                        # it is published (a plan that took over in the servo's past would not continue
                        # the commands it sent); the ticks between are the published plan's.
                        counters["skipped_ticks"] += due + lookahead - k
                        k = due + lookahead
                        follower.skip_to(k * dt)
                    try:
                        saved = follower.checkpoint()
                        q, qd, qdd = follower.state(k * dt)
                        if follower.plan_version != version:
                            plan = follower.plan()
                            if plan is not None:
                                published = board.publish(plan, k * dt)  # before the first command from it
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
                        restart_at_rest(err)
                        continue
                    slot = ring[k % SLOTS]
                    slot[1 : 1 + width], slot[1 + width : 1 + 2 * width], slot[1 + 2 * width :] = q, qd, qdd
                    slot[0] = k  # written last: the slot is complete once its index matches
                    k += 1
                timeout = max(0.0, epoch + (k - lookahead) * dt - time.perf_counter())
            try:
                msg = inbox.get(timeout=timeout)
            except queue.Empty:
                continue
            kind = msg[0]
            if kind in ("push", "pose") and follower is not None:
                row, stamp = msg[1], msg[2]
                errors, reason = (float("nan"), float("nan")), None
                try:
                    if kind == "pose":
                        if solver is None:
                            raise ValueError("pose sample, but the planner has no IK for this robot")
                        target, *errors = solver.solve(msg[3], msg[4], stamp)
                    else:
                        target = msg[3]
                    status = follower.push(stamp, target).value
                except SAMPLE_ERRORS as err:  # a bad pose (InvalidPoseError), target, or an overflow in IK
                    counters["sample_errors"] += 1
                    target, status, reason = None, "invalid", f"{type(err).__name__}: {err}"
                outbox.put(("push", row, status, target if kind == "pose" else None, *errors, reason))
            elif kind == "start":
                _, q0, epoch = msg
                follower = make_follower(spec, limits, rate_in, rate_out, groups=groups)
                follower.reset(0.0, np.asarray(q0, dtype=float))
                if solver is not None:
                    solver.reset(q0)
                k, version = 0, None
                counters = dict.fromkeys(counters, 0)
            elif kind == "end":
                summary = follower_summary(follower) if follower is not None else {}
                outbox.put(("ended", {**summary, **counters}))
                follower = None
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
    """Parent side: ``start_episode``, ``push``, ``command(k)``, ``results``, ``end_episode``, ``close``."""

    def __init__(self, spec: str, limits, groups: Sequence[Sequence[int]] | None, rate_in: float, rate_out: float,
                 width: int, lookahead: int, ik: dict | None = None) -> None:
        """``ik``: ``{"robot": name or path, "posture_weight": w}`` to solve pose samples here (``push_pose``)."""
        ctx = mp.get_context("spawn")  # never fork a process that holds GL contexts and threads
        self.width = width
        self._shm = shared_memory.SharedMemory(create=True, size=SLOTS * (3 * width + 1) * 8)
        self._ring = _ring(self._shm, width)
        self._ring[:, 0] = -1
        self._board_shm = shared_memory.SharedMemory(create=True, size=board_size())
        self.board = PlanBoard(self._board_shm.buf)
        self.board.clear()
        self._inbox, self._outbox = ctx.Queue(), ctx.Queue()
        groups = None if groups is None else tuple(tuple(g) for g in groups)
        self._proc = ctx.Process(target=_planner_main, name="uttg-planner", daemon=True,
                                 args=(self._shm.name, self._board_shm.name, width, spec, limits, groups, rate_in, rate_out, lookahead,
                                       ik, self._inbox, self._outbox))
        self._proc.start()
        self.error: str | None = None
        self._expect("ready", timeout=60.0)

    def _expect(self, kind: str, timeout: float) -> tuple:
        deadline = time.monotonic() + timeout
        while True:
            try:
                msg = self._outbox.get(timeout=max(0.01, deadline - time.monotonic()))
            except queue.Empty as err:
                raise PlannerProcessError(f"the planner process did not answer {kind!r} within {timeout:g} s "
                                          f"(alive: {self._proc.is_alive()})") from err
            if msg[0] == "error":
                raise PlannerProcessError(f"the planner process failed: {msg[1]}")
            if msg[0] == kind:
                return msg

    def start_episode(self, q0: np.ndarray, epoch: float) -> None:
        """Reset the follower at ``q0``; tick ``k`` is due at ``epoch + k / rate_out`` (``perf_counter``)."""
        self._ring[:, 0] = -1
        self.board.clear()
        self._inbox.put(("start", np.asarray(q0, dtype=float), float(epoch)))
        deadline = time.monotonic() + 1.0
        while self._ring[:, 0].max() < 0 and time.monotonic() < deadline:  # until the first ticks are computed
            time.sleep(0.0002)

    def push(self, row: int, stamp: float, target: np.ndarray) -> None:
        self._inbox.put(("push", row, float(stamp), np.asarray(target, dtype=float)))

    def push_pose(self, row: int, stamp: float, poses: np.ndarray, gripper: np.ndarray | None) -> None:
        """A pose sample: IK here in the child, then ``push``."""
        self._inbox.put(("pose", row, float(stamp), np.asarray(poses, dtype=float),
                         None if gripper is None else np.asarray(gripper, dtype=float)))

    def command(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Position, velocity, acceleration of tick ``k`` if the planner has written it (never blocks)."""
        slot = self._ring[k % SLOTS]
        if slot[0] != k:
            return None
        values = slot[1:].copy()
        if slot[0] != k:
            return None
        w = self.width
        return values[:w], values[w : 2 * w], values[2 * w :]

    @property
    def pid(self) -> int | None:
        return self._proc.pid

    def results(self) -> list[tuple]:
        """``(row, status, target, ik pos err mm, ik rot err deg, reason)`` of the pushes handled since the
        last call (``target`` only for pose samples, ``reason`` only for invalid ones)."""
        out = []
        while True:
            try:
                msg = self._outbox.get_nowait()
            except queue.Empty:
                return out
            if msg[0] == "push":
                out.append(msg[1:])
            elif msg[0] == "error":
                self.error = msg[1]

    def end_episode(self, timeout: float = 30.0) -> tuple[dict, list[tuple]]:
        """Stop sampling; returns the follower's counters and the push results still in flight."""
        self._inbox.put(("end",))
        late: list[tuple] = []
        deadline = time.monotonic() + timeout
        while True:
            try:
                msg = self._outbox.get(timeout=max(0.01, deadline - time.monotonic()))
            except queue.Empty as err:
                raise PlannerProcessError("the planner process did not end the episode") from err
            if msg[0] == "push":
                late.append(msg[1:])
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
            self.board = None
            for shm in (self._shm, self._board_shm):
                shm.close()
                shm.unlink()
