"""The hand-off between a source's background thread (device poll, socket receive) and the pipeline.

The thread ``put``s samples as they arrive; the pipeline ``drain``s whatever is there at each step and may
``wait`` for the next arrival (live clock) without busy-polling.
"""

from __future__ import annotations

import queue
import threading

from uttg_collect.sources.base import Sample


class SampleInbox:
    def __init__(self) -> None:
        self._queue: queue.SimpleQueue[Sample] = queue.SimpleQueue()
        self._event = threading.Event()

    def put(self, sample: Sample) -> None:
        self._queue.put(sample)
        self._event.set()

    def drain(self) -> list[Sample]:
        out = []
        while True:
            try:
                out.append(self._queue.get_nowait())
            except queue.Empty:
                return out

    def wait(self, timeout: float) -> None:
        self._event.wait(timeout)
        self._event.clear()

    def wake(self) -> None:
        """Release a waiting pipeline without a sample (e.g. the device failed)."""
        self._event.set()
