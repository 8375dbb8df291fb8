"""Observation reads handed to the servo thread, which does them in the bus's idle time right after its write.

Why: a serial bus takes one transaction at a time. A read under the bus lock from LeRobot's thread that
overlaps a tick delays that tick's write (measured p99 1.4 ms send lateness at 200 Hz with a 30 Hz loop of
observations); done by the servo right after its write it delays nothing, and the caller waits at most one
servo period plus the read. Once the servo has stopped (a bus error), the caller reads itself.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any


class BusReads:
    """Observation reads handed to the servo thread, which does them after its write (see ``observation``)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._pending: tuple[threading.Event, list[Any]] | None = None

    def _claim(self, request: tuple[threading.Event, list[Any]] | None = None) -> bool:
        with self._lock:
            if self._pending is None or (request is not None and self._pending is not request):
                return False
            self._pending = None
            return True

    def serve(self, read: Callable[[], Any]) -> None:
        """Servo thread: do the pending read, if any."""
        request = self._pending
        if request is not None and self._claim(request):
            done, box = request
            try:
                box.append(("ok", read()))
            except Exception as err:  # noqa: BLE001 - raised in the requesting thread
                box.append(("error", err))
            done.set()

    def read(self, read: Callable[[], Any], running: Callable[[], bool]) -> Any:
        """Requesting thread: the servo thread's read, or our own once the servo is not running."""
        request: tuple[threading.Event, list[Any]] = (threading.Event(), [])
        with self._lock:
            self._pending = request
        done, box = request
        while not done.wait(0.05):
            if not running() and self._claim(request):
                return read()
        status, value = box[0]
        if status == "error":
            raise value
        return value
