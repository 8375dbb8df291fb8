"""Freeze the planner process (SIGSTOP) at random moments during a live episode and measure what the servo sent.

A fast bimanual operator (``uttg_collect.evaluation.live_faults.FastOperator``) drives the ALOHA sim on the
wall clock; a thread stops the planner for 10-200 ms every 50-300 ms. Printed per method: stops, servo
underruns and how many of them were sent from the published plan, output-guard actions, limit violations of the
commands sent (position/velocity/acceleration/jerk, as finite differences at the servo rate), the largest
per-tick velocity and acceleration as a fraction of the limits, and the gripper range.

    uv run python scripts/bench_live_faults.py --seconds 20 --methods uttg-smooth uttg-fast uttg-precise
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from uttg_collect import metrics
from uttg_collect.evaluation.live_faults import run_with_faults


def measure(method: str, seconds: float, seed: int, faults: bool) -> dict:
    result, rig, pauses = run_with_faults(method, seconds, seed, faults)
    _, q = result.log.commands()
    dt = 1.0 / rig.config.generator.rate_out
    arm, grippers = list(rig.robot.arm_indices), list(rig.robot.gripper_indices)
    limits = rig.limits.subset(arm)
    v = np.abs(np.diff(q[:, arm], axis=0)) / dt / limits.velocity
    a = np.abs(np.diff(q[:, arm], n=2, axis=0)) / dt**2 / limits.acceleration
    return {
        "method": method,
        "stalls": len(pauses),
        "frozen_s": sum(pauses),
        "ticks": len(q),
        **{k: result.counters.get(k, 0) for k in ("command_underruns", "underrun_plan_ticks", "guard_acted")},
        "violations": metrics.limit_violations(q[:, arm], dt, limits),
        "nonfinite": metrics.nonfinite(q),
        "v_max_ratio": float(v.max()),
        "a_max_ratio": float(a.max()),
        "gripper_range": (float(q[:, grippers].min()), float(q[:, grippers].max())),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--methods", nargs="+", default=["uttg-smooth", "uttg-fast", "uttg-precise"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-faults", action="store_true", help="the same episode without freezing (control)")
    args = parser.parse_args()
    print(f"{platform.node()} {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, {time.strftime('%Y-%m-%d')}")
    print(
        f"{'method':14s} {'stalls':>6s} {'frozen':>7s} {'ticks':>6s} {'underrun':>8s} {'from plan':>9s} "
        f"{'guard':>5s} {'viol':>5s} {'v/vmax':>7s} {'a/amax':>7s} gripper"
    )
    for i, method in enumerate(args.methods):
        r = measure(method, args.seconds, args.seed + i, faults=not args.no_faults)
        print(
            f"{r['method']:14s} {r['stalls']:6d} {r['frozen_s']:6.1f}s {r['ticks']:6d} {r['command_underruns']:8d} "
            f"{r['underrun_plan_ticks']:9d} {r['guard_acted']:5d} {r['violations']:5d} {r['v_max_ratio']:7.3f} "
            f"{r['a_max_ratio']:7.3f} [{r['gripper_range'][0]:.3f}, {r['gripper_range'][1]:.3f}]"
        )


if __name__ == "__main__":
    main()
