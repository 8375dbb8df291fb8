"""The hand-off between a source's background thread (device poll, socket receive) and the pipeline.

The thread ``put``s samples as they arrive; the pipeline ``drain``s whatever is there at each step and may
``wait`` for the next arrival (live clock) without busy-polling. With ``maxlen`` the inbox keeps only the
newest samples, so a sender flooding it while nobody polls (between episodes) cannot exhaust memory.
"""

from __future__ import annotations

import threading
from collections import deque

from uttg_collect.sources.base import Sample


class SampleInbox:
    def __init__(self, maxlen: int | None = None) -> None:
        self._queue: deque[Sample] = deque(maxlen=maxlen)
        self._lock = threading.Lock()
        self._event = threading.Event()

    def put(self, sample: Sample) -> bool:
        """Add ``sample``; True when the inbox was full and its oldest sample was dropped for it."""
        with self._lock:
            full = self._queue.maxlen is not None and len(self._queue) == self._queue.maxlen
            self._queue.append(sample)
        self._event.set()
        return full

    def drain(self) -> list[Sample]:
        with self._lock:
            out = list(self._queue)
            self._queue.clear()
        return out

    def wait(self, timeout: float) -> None:
        self._event.wait(timeout)
        self._event.clear()

    def wake(self) -> None:
        """Release a waiting pipeline without a sample (e.g. the device failed)."""
        self._event.set()
