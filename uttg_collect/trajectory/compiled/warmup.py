"""Load (or compile) every kernel a generator uses, before the first real plan needs it.

A kernel is loaded from the disk cache, or compiled, on its first call: ~1 s warm, ~15 s cold on the 2-core
reference machine. A process that plans against the wall clock calls ``load_kernels()`` while it starts, so
that cost never lands inside an episode.
"""

from __future__ import annotations

import numpy as np

from uttg_collect.trajectory.generator import GeneratorConfig, Mode, OnlineGenerator
from uttg_collect.trajectory.limits import JointLimits


def load_kernels() -> None:
    """Run both modes through a start-up move, re-plans, a pulled-back (reach) plan and a jump."""
    limits = JointLimits(np.full(2, -2.0), np.full(2, 2.0), np.ones(2), np.full(2, 4.0), np.full(2, 40.0))
    for mode in (Mode.RAPID, Mode.PRECISE):
        generator = OnlineGenerator(limits, GeneratorConfig(mode=mode, input_period=0.04, reach_fraction=0.9))
        generator.reset(0.0, np.zeros(2))
        for k in range(160):
            t = 0.005 * k
            if k % 8 == 0:
                generator.push(t, np.full(2, 0.3 * np.sin(4 * t) + (1.5 if k >= 96 else 0.0)))
            generator.state(t)
