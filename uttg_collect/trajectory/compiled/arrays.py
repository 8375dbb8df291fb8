"""The one array form the kernels are called with: C-contiguous, writable float64.

numba compiles one machine-code version per argument type, and a read-only or strided array is another type:
passed once mid-episode, it would compile a new version on the spot (seconds). The Python wrappers therefore
hand every per-call array over in this form (a copy only when the caller's array is not already in it); the
limit tables, always read-only, are their own fixed form.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uttg_collect.trajectory.types import FloatArray


def c_floats(x: Any) -> FloatArray:
    """``x`` as a C-contiguous, writable float64 array (``x`` itself when it already is one)."""
    if isinstance(x, np.ndarray) and x.dtype == np.float64 and x.flags.c_contiguous and x.flags.writeable:
        return x
    return np.array(x, dtype=np.float64, order="C")
