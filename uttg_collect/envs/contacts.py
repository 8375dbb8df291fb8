"""Which geoms touch in the current state: the raw material of every contact-based task reward."""

from __future__ import annotations

import mujoco
import numpy as np


class ContactSet:
    """Unordered geom-id pairs in contact in the current state."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        n = data.ncon
        geoms = np.sort(np.asarray(data.contact.geom[:n]).reshape(n, 2), axis=1) if n else np.zeros((0, 2), int)
        self._pairs = {(int(a), int(b)) for a, b in geoms}

    def touching(self, a: int, b: int) -> bool:
        return (min(a, b), max(a, b)) in self._pairs

    def any(self, a: int, others: tuple[int, ...]) -> bool:
        return any(self.touching(a, b) for b in others)

    def any_pair(self, firsts: tuple[int, ...], b: int) -> bool:
        return any(self.touching(a, b) for a in firsts)
