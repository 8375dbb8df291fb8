"""Start-up cost of the compiled planner: cold compile (empty cache) and warm start (cached), side by side.

Each case is a fresh Python process that imports the generator, runs a rapid-mode episode start (PTP move,
re-plans, a jump) and reports: import time, time to the first plans, and their sum. The cold case points
``NUMBA_CACHE_DIR`` at an empty directory (what a fresh install or CI sees); the warm case runs again on the
cache the cold one wrote (every later process: uttg-record's planner process, each test).

    uv run python scripts/bench_startup.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

CHILD = """
import json, time
t0 = time.perf_counter()
import numpy as np
from uttg_collect.trajectory.generator import GeneratorConfig, Mode, OnlineGenerator
from uttg_collect.trajectory.limits import JointLimits
t1 = time.perf_counter()
lim = JointLimits(np.full(3, -2.0), np.full(3, 2.0), np.ones(3), np.full(3, 4.0), np.full(3, 40.0))
for mode in (Mode.RAPID, Mode.PRECISE):
    gen = OnlineGenerator(lim, GeneratorConfig(mode=mode, input_period=0.04))
    gen.reset(0.0, np.zeros(3))
    for k in range(200):
        t = 0.005 * k
        if k % 8 == 0:
            gen.push(t, np.full(3, 0.3 * np.sin(t) + (1.5 if k == 120 else 0.0)))
        gen.state(t)
t2 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_plans_s": t2 - t1, "total_s": t2 - t0}))
"""


def run(cache: str) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    load = os.getloadavg()[0]
    cold, warm = [], []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as cache:
            cold.append(run(cache))
            warm.append(run(cache))
    for name, runs in (("cold (empty cache)", cold), ("warm (cached)", warm)):
        med = {k: float(np.median([r[k] for r in runs])) for k in runs[0]}
        print(
            f"{name:20s} import {med['import_s']:.2f} s, first plans {med['first_plans_s']:.2f} s, "
            f"total {med['total_s']:.2f} s (median of {len(runs)})"
        )
    print(f"load average {load:.2f} -> {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs, {time.strftime('%Y-%m-%d')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
