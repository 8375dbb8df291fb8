"""One math thread per worker process: N workers on N cores must not each start a pool of N threads.

Light on purpose (no numpy import). The variables are set only around starting the forkserver the local
workers are forked from (they inherit them; the launcher keeps its own), and inside a worker itself.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator

THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")


@contextlib.contextmanager
def single_threaded_env() -> Iterator[None]:
    """The variables at 1 for processes started inside the block; the old values back afterwards."""
    old = {name: os.environ.get(name) for name in THREAD_VARS}
    os.environ.update({name: "1" for name in THREAD_VARS})
    try:
        yield
    finally:
        for name, value in old.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def single_threaded() -> None:
    """In a worker process: the variables (for what starts later), and torch's intra-op pool (torch may be
    imported already)."""
    os.environ.update({name: "1" for name in THREAD_VARS})
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)
