"""Stream benchmark at several input rates, side by side with the baselines in one run.

Runs what ``uttg-evaluate stream`` runs, checks the smooth/fast operating points against ``linear`` measured
in the same run, and (with ``--readme``) writes the table between the bench markers of that file (docs/benchmarks.md).

    uv run python scripts/bench_stream.py --input <recordings.npz> --readme docs/benchmarks.md
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import re
import sys
from pathlib import Path

import numpy as np

from uttg_collect.evaluation.recording import load_joint_stream
from uttg_collect.evaluation.stream import benchmark
from uttg_collect.kinematics.robot_config import load_robot

METHODS = [
    "zoh",
    "linear",
    "ruckig",
    "uttg-precise",
    "uttg-rapid",
    "uttg-precise+kf",
    "uttg-rapid+kf",
    "uttg-smooth",
    "uttg-fast",
]
START, END = "<!-- bench:stream:start -->", "<!-- bench:stream:end -->"


def targets(rate: float, res: dict, base: dict) -> dict[str, bool]:
    """The operating points the presets are tuned for, relative to linear measured in the same run
    (printed to stderr; the README table carries the figures only)."""
    low = rate <= 10
    s, f = res["uttg-smooth"], res["uttg-fast"]
    ok = lambda r: r["limit_violations"] == 0 and r["nonfinite"] == 0  # noqa: E731
    smooth = (
        ok(s)
        and s["mav"] <= (0.8 if low else 0.6) * base["mav"]
        and s["jerk_rms"] <= 0.2 * base["jerk_rms"]
        and s["latency_ms"] <= base["latency_ms"]
        and s["tracking_error"] <= (0.003 if low else 0.002)
    )
    fast = (
        ok(f)
        and f["latency_ms"] <= (0.6 if low else 0.5) * base["latency_ms"]
        and f["mav"] <= base["mav"]
        and f["jerk_rms"] <= 0.5 * base["jerk_rms"]
        and f["tracking_error"] <= (0.005 if low else 0.003)
    )
    return {"smooth": smooth, "fast": fast, "plan_p99_le_1ms": max(r["plan_ms_p99"] for r in res.values()) <= 1.0}


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os

    return f"{platform.machine()}, {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def table(all_results: dict[float, dict]) -> str:
    lines = [
        f"Measured {datetime.date.today().isoformat()} on {machine()} (`scripts/bench_stream.py`, 25 dev episodes, output 200 Hz, 12 arm joints).",
        "",
        "| input | method | MAV [rad/s²] | jerk RMS [rad/s³] | latency [ms] | error [mrad] | max error [mrad] | limit violations | plan p99 [ms] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for rate, res in all_results.items():
        for name, r in res.items():
            lines.append(
                f"| {rate:g} Hz | {name} | {r['mav']:.3f} | {r['jerk_rms']:.0f} | {r['latency_ms']:.1f} | "
                f"{1000 * r['tracking_error']:.2f} | {1000 * r['max_error']:.0f} | {r['limit_violations']} | {r['plan_ms_p99']:.2f} |"
            )
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--input", required=True, type=Path)
    parser.add_argument("--rates", default="10,25,50")
    parser.add_argument("--rate-out", type=float, default=200.0)
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--episodes", type=int, default=None, help="use only the first N episodes")
    parser.add_argument("--readme", type=Path, default=None)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()

    robot = load_robot("aloha")
    episodes = load_joint_stream(args.input)[: args.episodes]
    limits, joints = robot.action_limits(), np.asarray(robot.arm_indices)
    methods = args.methods.split(",")
    all_results, checks = {}, {}
    for rate in [float(r) for r in args.rates.split(",")]:
        bench = benchmark(
            episodes, methods, rate, args.rate_out, limits, joints, progress=True, groups=robot.actuator_groups
        )
        all_results[rate] = bench.results
        if {"linear", "uttg-smooth", "uttg-fast"} <= set(methods):
            checks[rate] = targets(rate, bench.results, bench.results["linear"])
        print(f"{rate:g} Hz done: {checks.get(rate)}", file=sys.stderr)
    text = table(all_results)
    print(text)
    if args.json:
        args.json.write_text(
            json.dumps(
                {
                    "results": {str(k): v for k, v in all_results.items()},
                    "checks": {str(k): v for k, v in checks.items()},
                },
                indent=2,
            )
        )
    if args.readme:
        readme = args.readme.read_text()
        if START not in readme or END not in readme:
            print(f"{args.readme} has no {START} ... {END} markers", file=sys.stderr)
            return 2
        readme = re.sub(re.escape(START) + ".*?" + re.escape(END), START + "\n" + text + "\n" + END, readme, flags=re.S)
        args.readme.write_text(readme)
    return 0


if __name__ == "__main__":
    sys.exit(main())
