"""The running plan in shared memory, so the servo can continue it when the planner falls behind.

The planner process publishes the follower's plan (coefficients, :mod:`uttg_collect.trajectory.piecewise`)
each time it changes, *before* it writes the first ring command computed from it, tagged with the time from
which it is in effect. Two slots are written alternately: a plan being written (or a writer stopped halfway,
e.g. SIGSTOP) never hides the previous complete one. Reading needs no lock: ``version`` changes with every
publish, and a reader that saw it change while copying reads again.

Why evaluating a published plan continues exactly the commands already sent: a plan ends at rest within the
limits and takes over from the running one with equal position, velocity and acceleration *at its start tick*,
so it may only be used if the servo had not yet decided that tick from another plan. The handshake:

- the servo marks the tick it is deciding and every tick it has decided (``begin_tick``, ``mark_sent``); on the first tick of an underrun it takes the
  newest plan in effect (everything it sent before came from the planner's ring, which the planner writes
  after publishing); during an underrun it takes a new plan only if the plan starts at the current tick or
  later, and it records every plan it takes (``accepted``);
- the planner, after publishing a plan that starts at tick ``k``, looks whether the servo has already decided
  ``k`` without taking it (a stall inside the re-plan, e.g. SIGSTOP); then it undoes the re-plan and re-plans a
  lookahead later (see :mod:`planner_process`).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from uttg_collect.trajectory.piecewise import GroupedPlan, PlanPackingError, from_flat, to_flat

#: header: version, active slot, per slot (valid_from, used values, slot version, episode generation), the
#: servo's last decided tick, the version of the plan the servo last took, the tick the servo is deciding, the
#: episode generation readers accept
HEADER = 14
_PER_SLOT = 4
_SENT, _ACCEPTED, _DECIDING, _GENERATION = 10, 11, 12, 13
#: values per slot: 512 pieces of degree 5 over 14 joints with room to spare
CAPACITY = 65536


def board_size() -> int:
    """Bytes of the shared-memory block."""
    return 8 * (HEADER + 2 * CAPACITY)


class PlanBoard:
    """Both sides of the board over one float64 buffer of :func:`board_size` bytes."""

    def __init__(self, buffer: Any) -> None:
        self._values: np.ndarray = np.ndarray((HEADER + 2 * CAPACITY,), dtype=np.float64, buffer=buffer)
        self._cache: dict[tuple[int, float], list] = {}
        self._taken: tuple[float, list] | None = None  # (version, plan) the servo continues

    def clear(self, generation: int = 0) -> None:
        """Empty, for episode ``generation``: a plan published later for another generation (the planner still
        finishing the previous episode) is never read."""
        self._values[:HEADER] = 0.0
        self._values[_GENERATION] = generation
        self._values[1] = -1.0  # no plan yet
        self._values[_SENT] = self._values[_DECIDING] = -1.0
        self._values[_ACCEPTED] = 0.0
        self._cache.clear()
        self._taken = None

    def _slot(self, slot: int) -> np.ndarray:
        start = HEADER + slot * CAPACITY
        return self._values[start : start + CAPACITY]

    # -- the servo's progress -----------------------------------------------------------------------
    def begin_tick(self, tick: int) -> None:
        """Servo: deciding tick ``tick`` now (before it reads the ring or the board)."""
        self._values[_DECIDING] = tick

    def mark_sent(self, tick: int) -> None:
        """Servo: tick ``tick`` is decided (a plan published later cannot take over at or before it)."""
        self._values[_SENT] = tick

    @property
    def last_sent(self) -> int:
        return int(self._values[_SENT])

    def settled_sent(self, timeout_s: float = 0.005) -> int:
        """Planner: the servo's last decided tick, once it is not in the middle of deciding one (so that
        ``accepted`` is final for it)."""
        deadline = time.perf_counter() + timeout_s
        while self._values[_DECIDING] > self._values[_SENT] and time.perf_counter() < deadline:
            pass
        return int(self._values[_SENT])

    @property
    def accepted(self) -> float:
        """Version of the plan the servo last took (0: none)."""
        return float(self._values[_ACCEPTED])

    # -- writer (planner process) -----------------------------------------------------------------
    def publish(self, plan: GroupedPlan, valid_from: float, generation: int = 0) -> float:
        """Publish ``plan`` of episode ``generation``, in effect from ``valid_from``; returns its version."""
        header = self._values
        slot = 0 if header[1] != 0 else 1
        used = to_flat(plan, self._slot(slot))
        base = 2 + _PER_SLOT * slot
        stamp = header[0] + 1
        header[base], header[base + 1], header[base + 2] = valid_from, used, stamp
        header[base + 3] = generation
        header[1] = slot
        header[0] = stamp  # written last: readers see a complete slot
        return stamp

    # -- reader (servo thread) --------------------------------------------------------------------
    def plan_at(self, t: float, first_underrun_tick: bool) -> list | None:
        """The plan to continue at ``t`` (see module docstring), or None (nothing usable yet)."""
        found = self._read(t)
        if found is not None:
            stamp, valid_from, plan = found
            if first_underrun_tick or valid_from >= t - 1e-9 or (self._taken and self._taken[0] == stamp):
                if not (self._taken and self._taken[0] == stamp):
                    self._values[_ACCEPTED] = stamp  # before the tick is marked sent
                self._taken = (stamp, plan)
                return plan
        return self._taken[1] if self._taken else None

    def _read(self, t: float, attempts: int = 3) -> tuple[float, float, list] | None:
        header = self._values
        for _ in range(attempts):
            version, active = header[0], int(header[1])
            if active < 0:
                return None
            slot = active if header[2 + _PER_SLOT * active] <= t else 1 - active
            base = 2 + _PER_SLOT * slot
            valid_from, used, stamp = header[base], int(header[base + 1]), header[base + 2]
            if stamp <= 0 or valid_from > t or header[base + 3] != header[_GENERATION]:
                return None
            key = (slot, stamp)
            if key in self._cache:
                return stamp, valid_from, self._cache[key]
            flat = self._slot(slot)[:used].copy()
            if header[0] != version:
                continue  # a publish overlapped the copy: read again
            try:
                plan = from_flat(flat)
            except PlanPackingError:
                return None
            self._cache = {key: plan}
            return stamp, valid_from, plan
        return None
