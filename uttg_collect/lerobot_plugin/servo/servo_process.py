"""LeRobot's side of the servo process (:mod:`.host`): spawn it, push actions, ask for observations, stop it.

Actions go down the pipe without an answer (``send_action`` never waits for the servo); requests
(observation, scene snapshot, stats, stop) wait for theirs. One lock keeps a request and its answer together
when LeRobot calls from more than one thread (lerobot-rollout's inference thread). The servo reports a stop
on a bus error through a shared event, so ``send_action`` checks it without a round trip.
"""

from __future__ import annotations

import atexit
import logging
import multiprocessing as mp
import threading
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from uttg_collect.lerobot_plugin.errors import UttgPluginError
from uttg_collect.lerobot_plugin.servo.image_slots import ImageSlots

logger = logging.getLogger(__name__)

if TYPE_CHECKING:  # the host loads the pipeline (and PlaCo through it): not when LeRobot scans the plugin
    from uttg_collect.lerobot_plugin.servo.host import HostSpec


class ServoError(UttgPluginError):
    """The servo process failed to start, stopped on a bus error, or did not answer."""


class ServoProcess:
    """The spawned servo process (see module docstring); ``close`` stops it."""

    def __init__(self, spec: HostSpec, start_timeout_s: float) -> None:
        from uttg_collect.lerobot_plugin.servo.host import host_main

        ctx = mp.get_context("spawn")  # never fork a process that holds GL contexts, threads, open buses
        self._conn, child = ctx.Pipe()
        self.failed = ctx.Event()
        self._lock = threading.Lock()
        # not a daemon: the servo process starts the planner's process itself
        self._proc = ctx.Process(target=host_main, name="uttg-servo", args=(child, spec, self.failed))
        self._proc.start()
        child.close()
        try:
            kind, info = self._receive(start_timeout_s, "start")
        except BaseException:
            self._kill()
            raise
        if kind != "ready":
            self._proc.join(10.0)
            raise ServoError(f"uttg_servo: {info}")
        self.epoch: float = info["epoch"]
        self.start_s: float = info["start_s"]
        self.images = ImageSlots(info["images"])
        # A LeRobot command that ends on an exception without disconnect() (lerobot-rollout's config checks run
        # after connect) would otherwise wait forever at exit: multiprocessing joins the servo process, which
        # waits for its pipe. atexit runs this before multiprocessing's join (last registered, first run).
        atexit.register(self._close_at_exit)

    def _close_at_exit(self) -> None:
        if self._proc.is_alive():
            logger.warning("uttg_servo: exiting without disconnect(): stopping the servo and the inner robot")
            self.close()

    def _receive(self, timeout: float, what: str) -> tuple[str, Any]:
        deadline = time.monotonic() + timeout
        while not self._conn.poll(0.05):
            if not self._proc.is_alive():
                raise ServoError(f"uttg_servo: the servo process exited (code {self._proc.exitcode}) during {what}")
            if time.monotonic() > deadline:
                raise ServoError(
                    f"uttg_servo: the servo process did not answer {what} within {timeout:g} s "
                    "(raise --robot.start_timeout_s on a slow machine)"
                )
        try:
            return self._conn.recv()
        except EOFError as err:
            raise ServoError(f"uttg_servo: the servo process closed its pipe during {what}") from err

    def push(self, q: np.ndarray) -> None:
        """An action (SI, model order), stamped now."""
        with self._lock:
            self._conn.send(("act", time.perf_counter(), q))

    def announce(self, episode: int) -> None:
        with self._lock:
            self._conn.send(("episode", episode))

    def request(self, kind: str, timeout: float = 30.0) -> Any:
        with self._lock:
            try:
                self._conn.send((kind,))
            except (BrokenPipeError, OSError) as err:
                raise ServoError(f"uttg_servo: the servo process is gone ({err})") from err
            status, value = self._receive(timeout, kind)
            if status == "ok" and kind == "obs":
                value = self.images.unpack(value)  # before the next request may overwrite the segments
        if status == "error":
            raise ServoError(f"uttg_servo: {kind} failed in the servo process: {value}")
        return value

    @property
    def alive(self) -> bool:
        return self._proc.is_alive()

    def close(self, timeout: float = 30.0) -> dict[str, Any]:
        """Stop the servo, then the inner robot disconnects (in the servo process); returns its summary."""
        atexit.unregister(self._close_at_exit)
        try:
            if self._proc.is_alive():
                return self.request("stop", timeout) or {}
            return {}
        finally:
            self._proc.join(10.0)
            self._kill()
            self._conn.close()
            if hasattr(self, "images"):
                self.images.close()

    def _kill(self) -> None:
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(5.0)
