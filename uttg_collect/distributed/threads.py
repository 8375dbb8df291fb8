"""One math thread per worker process: N workers on N cores must not each start a pool of N threads.

Light on purpose (no numpy import): a launcher sets these before anything starts a thread pool, and the
worker processes inherit them.
"""

from __future__ import annotations

import os

THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")


def single_threaded_env() -> None:
    for name in THREAD_VARS:
        os.environ[name] = "1"


def single_threaded() -> None:
    """In a worker: the variables, and torch's intra-op pool (torch may be imported already)."""
    single_threaded_env()
    import sys

    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)
