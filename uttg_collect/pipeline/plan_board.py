"""The running plan in shared memory, so the servo can continue it when the planner falls behind.

The planner process publishes the follower's plan (coefficients, :mod:`uttg_collect.trajectory.piecewise`)
each time it changes, *before* it writes the first ring command computed from it, tagged with the time from
which it is in effect. Two slots are written alternately: a plan being written (or a writer stopped halfway,
e.g. SIGSTOP) never hides the previous complete one. Reading needs no lock: ``version`` changes with every
publish, and a reader that saw it change while copying reads again.

Why the servo can trust the newest plan in effect at ``t``: a plan ends at rest within the limits and takes over
from the running one with equal position, velocity and acceleration, and the planner never re-plans for a tick
the servo has already sent (it skips ahead, see :mod:`planner_process`), so evaluating it continues exactly the
commands already sent.
"""

from __future__ import annotations

import numpy as np

from uttg_collect.trajectory.piecewise import GroupedPlan, PlanPackingError, from_flat, to_flat

#: header: version, active slot, then per slot (valid_from, used values, slot version)
HEADER = 8
#: values per slot: 512 pieces of degree 5 over 14 joints with room to spare
CAPACITY = 65536


def board_size() -> int:
    """Bytes of the shared-memory block."""
    return 8 * (HEADER + 2 * CAPACITY)


class PlanBoard:
    """Both sides of the board over one float64 buffer of :func:`board_size` bytes."""

    def __init__(self, buffer) -> None:
        self._values = np.ndarray((HEADER + 2 * CAPACITY,), dtype=np.float64, buffer=buffer)
        self._cache: dict[tuple[int, float], list] = {}

    def clear(self) -> None:
        self._values[:HEADER] = 0.0
        self._values[1] = -1.0  # no plan yet
        self._cache.clear()

    def _slot(self, slot: int) -> np.ndarray:
        start = HEADER + slot * CAPACITY
        return self._values[start : start + CAPACITY]

    # -- writer (planner process) -----------------------------------------------------------------
    def publish(self, plan: GroupedPlan, valid_from: float) -> None:
        header = self._values
        slot = 0 if header[1] != 0 else 1
        used = to_flat(plan, self._slot(slot))
        base = 2 + 3 * slot
        header[base], header[base + 1], header[base + 2] = valid_from, used, header[0] + 1
        header[1] = slot
        header[0] += 1  # written last: readers see a complete slot

    # -- reader (servo thread) --------------------------------------------------------------------
    def plan_at(self, t: float, attempts: int = 3) -> list | None:
        """The newest published plan in effect at ``t``, or None (none yet, or not readable right now)."""
        header = self._values
        for _ in range(attempts):
            version, active = header[0], int(header[1])
            if active < 0:
                return None
            slot = active if header[2 + 3 * active] <= t else 1 - active
            base = 2 + 3 * slot
            valid_from, used, stamp = header[base], int(header[base + 1]), header[base + 2]
            if stamp <= 0 or valid_from > t:
                return None
            key = (slot, stamp)
            if key in self._cache:
                return self._cache[key]
            flat = self._slot(slot)[:used].copy()
            if header[0] != version:
                continue  # a publish overlapped the copy: read again
            try:
                plan = from_flat(flat)
            except PlanPackingError:
                return None
            self._cache = {key: plan}
            return plan
        return None
