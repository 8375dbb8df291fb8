"""The "no jump" check of the plugin tests: finite differences of the commands against the robot's limits.

For a path with ``|q'| <= v_max`` and ``|q''| <= a_max`` sampled at times ``t_0 < t_1 < ...`` (any spacing):

- ``|q_{k+1} - q_k| <= v_max (t_{k+1} - t_k)`` (mean value theorem), and
- the second divided difference ``2 q[t_{k-1}, t_k, t_{k+1}]`` is a weighted mean of ``q''`` (the B-spline
  (hat) kernel has unit mass, valid for a C1 path with bounded ``q''``), so ``|.| <= a_max``.

Both are exact bounds at whatever rate the commands are sampled, so the only slack is floating-point
rounding (``REL`` of the bound plus ``ABS`` rad). A one-tick step of even a tenth of a millimetre-per-tick
beyond the limit fails.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from uttg_collect.trajectory.limits import JointLimits

REL = 1e-6
ABS = 1e-9


def worst_ratios(
    times: np.ndarray, commands: np.ndarray, limits: JointLimits, skip_acceleration: Sequence[int] = ()
) -> tuple[float, float]:
    """Largest finite-difference velocity and acceleration as fractions of the limits (1.0 = at the limit)."""
    t = np.asarray(times, dtype=float)
    q = np.asarray(commands, dtype=float)
    assert q.ndim == 2 and len(t) == len(q) >= 3 and np.all(np.diff(t) > 0) and np.all(np.isfinite(q))
    h = np.diff(t)[:, None]
    slope = np.diff(q, axis=0) / h
    v_ratio = np.abs(slope) / limits.velocity
    second = 2.0 * np.diff(slope, axis=0) / (h[1:] + h[:-1])
    a_ratio = np.abs(second) / limits.acceleration
    a_ratio[:, list(skip_acceleration)] = 0.0
    return float(v_ratio.max()), float(a_ratio.max())


def assert_within_limits(
    times: np.ndarray, commands: np.ndarray, limits: JointLimits, skip_acceleration: Sequence[int] = ()
) -> tuple[float, float]:
    """Fail on any finite difference beyond the velocity or acceleration limit (see module docstring)."""
    t = np.asarray(times, dtype=float)
    q = np.asarray(commands, dtype=float)
    h = np.diff(t)[:, None]
    step = np.abs(np.diff(q, axis=0))
    v_bound = limits.velocity * h * (1 + REL) + ABS
    bad = np.argwhere(step > v_bound)
    assert len(bad) == 0, (
        f"velocity beyond the limit at sample {bad[0][0]}, joint {bad[0][1]}: "
        f"{step[tuple(bad[0])]:.6g} rad in {h[bad[0][0], 0]:.6g} s"
    )
    slope = np.diff(q, axis=0) / h
    second = np.abs(2.0 * np.diff(slope, axis=0) / (h[1:] + h[:-1]))
    a_bound = limits.acceleration * (1 + REL) + 2 * ABS / (h[1:] * (h[1:] + h[:-1]))
    over = second > a_bound
    over[:, list(skip_acceleration)] = False
    bad = np.argwhere(over)
    assert len(bad) == 0, (
        f"acceleration beyond the limit at sample {bad[0][0] + 1}, joint {bad[0][1]}: "
        f"{second[tuple(bad[0])]:.6g} rad/s^2"
    )
    return worst_ratios(t, q, limits, skip_acceleration)


def record_commands(pipeline: Any, into: list[tuple[float, np.ndarray]]) -> None:
    """Append (time, command) for every ``pipeline.command(k, t)`` call: the servo's ticks, i.e. exactly
    what ``get_action()`` can return."""
    original = pipeline.command

    def command(k: int, t: float, late: float | None = None) -> np.ndarray | None:
        q = original(k, t, late)
        if q is not None:
            into.append((float(t), np.array(q, dtype=float)))
        return q

    pipeline.command = command
