"""Speed-adaptive smoothing for the rapid-mode generator: One Euro's principle in front of and inside the plan.

The One Euro filter (Casiez et al., CHI 2012) is a first-order low-pass whose cutoff rises with the speed,
``fc = min_cutoff + beta * |dx_hat|``: hard smoothing where the operator is slow (encoder ticks, tremor,
tracking noise), little lag where the operator moves. The generator uses it twice (both off by default):

1. ``adaptive_min_cutoff`` / ``adaptive_beta`` / ``adaptive_d_cutoff``: every accepted sample is filtered per
   joint before it becomes a knot target or reaches the predictor. On the leader-arm recordings about 60 %
   of the time a joint rests or creeps by single encoder ticks; a C2 plan that reaches each raw tick within
   one input period and stops there has *more* velocity variation than linear interpolation (a smooth
   rest-to-rest move of d in T peaks at 1.5 d / T), so the tick flicker, not the motion, dominates MAV.
2. ``lead_speed``: the predicted knots lead the (filtered) newest target by the fraction
   ``|v| / (|v| + lead_speed)`` of the predictor's lead, per joint, ``v`` being One Euro's speed estimate.
   A slow joint gets no extrapolation (a Kalman velocity estimated from ticks is mostly noise, and a noisy
   lead is acceleration); a fast one gets the full lead (latency). This is the speed-adaptive horizon.

The plan itself is still the smoothing spline from the exact running state (C2 across re-plans) and is
time-scaled into the limits: the adaptation changes only the knot targets. Pure numpy, time passed in.
"""

from __future__ import annotations

import numpy as np

from uttg_collect.trajectory.types import FloatArray


def lead_factor(speed: FloatArray | float, lead_speed: float) -> FloatArray:
    """Fraction ``(J,)`` of the predictor's lead a joint moving at ``speed`` [rad/s] gets: 0 at rest, -> 1 fast,
    strictly increasing in ``|speed|``; ``lead_speed`` [rad/s] is the speed that gets half of it."""
    magnitude: FloatArray = np.abs(np.asarray(speed, dtype=float))
    return magnitude / (magnitude + lead_speed)
