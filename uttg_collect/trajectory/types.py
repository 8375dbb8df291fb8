"""Array type aliases shared by the trajectory, prediction and metrics code."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

#: joint positions, velocities, times, coefficients: anything numeric in float64
FloatArray = npt.NDArray[np.float64]
#: joint indices
IntArray = npt.NDArray[np.int_]
#: masks
BoolArray = npt.NDArray[np.bool_]
