"""Speed-adaptive minimum-stretch: the key comparison side by side in one run.

Runs ``linear``, the One Euro sweep, the old presets and the new (speed-adaptive) presets on the same recordings
with the project's ``score_run`` (``uttg_collect.evaluation.stream.benchmark``) and prints each method's MAV,
jerk and latency next to linear's. One table per (input rate, transport delay).

    uv run python scripts/study_adaptive.py --input <recordings.npz> [--episodes 8] [--rates 25,10] [--delay-ms 0,80]
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
from pathlib import Path

import numpy as np

from uttg_collect.evaluation.recording import load_joint_stream
from uttg_collect.evaluation.stream import benchmark
from uttg_collect.kinematics.robot_config import load_robot

ONE_EURO = ["oneeuro:min_cutoff=1:beta=64", "oneeuro:min_cutoff=1:beta=16", "oneeuro:min_cutoff=1:beta=4"]
#: the presets as they were before the speed-adaptive parameters (2026-12-17)
OLD_PRESETS = [
    "uttg-rapid+kf:grid_periods=1.5:horizon_periods=0:points=1:mu=0.5:q=2:tick=0:reach=0.9",
    "uttg-rapid+kf:grid_periods=1:horizon_periods=1:points=1:mu=0.8:q=5:tick=0:reach=0.9",
]
METHODS = ["linear", *ONE_EURO, *OLD_PRESETS, "uttg-smooth", "uttg-fast"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--input", required=True, type=Path, help="joint recordings (.npz with action, timestamp)")
    parser.add_argument("--episodes", type=int, default=None, help="use only the first N episodes")
    parser.add_argument("--rates", default="25,10", help="input rates [Hz]")
    parser.add_argument("--delay-ms", default="0,80", help="transport delays [ms] (each run at the first rate)")
    parser.add_argument("--rate-out", type=float, default=200.0)
    parser.add_argument("--methods", default=None, help="comma-separated method specs (default: the comparison)")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()

    robot = load_robot("aloha")
    episodes = load_joint_stream(args.input)[: args.episodes]
    limits, joints = robot.action_limits(), np.asarray(robot.arm_indices)
    methods = args.methods.split(",") if args.methods else METHODS
    if "linear" not in methods:
        methods = ["linear", *methods]
    rates = [float(r) for r in args.rates.split(",")]
    delays = [float(d) for d in args.delay_ms.split(",")]
    cases = [(r, 0.0) for r in rates] + [(rates[0], d) for d in delays if d > 0]
    print(f"{datetime.date.today().isoformat()}, {len(episodes)} episodes, output {args.rate_out:g} Hz")
    record = {}
    for rate, delay in cases:
        res = benchmark(
            episodes, methods, rate, args.rate_out, limits, joints, delay_s=delay / 1000.0, groups=robot.actuator_groups
        ).results
        base = res["linear"]
        print(
            f"\n{rate:g} Hz, delay {delay:g} ms  (linear: MAV {base['mav']:.3f} rad/s², jerk {base['jerk_rms']:.0f},"
            f" latency {base['latency_ms']:.1f} ms)"
        )
        print(f"{'method':<92} {'MAV×':>6} {'jerk×':>6} {'lat ms':>7} {'lat×':>5} {'err':>6} {'err0':>6} {'viol':>5}")
        for name, r in res.items():
            print(
                f"{name:<92} {r['mav'] / base['mav']:6.3f} {r['jerk_rms'] / base['jerk_rms']:6.3f} "
                f"{r['latency_ms']:7.1f} {r['latency_ms'] / base['latency_ms']:5.2f} {1000 * r['tracking_error']:6.2f} "
                f"{1000 * r['tracking_error_lag0']:6.2f} {r['limit_violations'] + r['nonfinite']:5d}"
            )
        sys.stdout.flush()
        record[f"{rate:g}Hz_{delay:g}ms"] = res
    if args.json:
        args.json.write_text(json.dumps(record, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
