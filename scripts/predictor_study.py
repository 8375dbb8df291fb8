"""Predictor under transport delay (the paper's Fig. 7): tracking error with and without the Kalman predictor.

For each delay, runs each mode with and without ``+kf`` on the same episodes and reports the error at lag 0
(what the robot is behind the operator *now*) and the MAV; writes a markdown table and a PNG plot, and
optionally puts both into the README between the predictor markers.

    uv run python scripts/predictor_study.py --input <recordings.npz> \
        --out docs/predictor_study.png --readme docs/benchmarks.md
"""

from __future__ import annotations

import argparse
import datetime
import re
import sys
from pathlib import Path

import numpy as np

from uttg_collect.evaluation.recording import load_joint_stream
from uttg_collect.evaluation.stream import benchmark
from uttg_collect.kinematics.robot_config import load_robot
from uttg_collect.settings import GeneratorSettings

START, END = "<!-- bench:predictor:start -->", "<!-- bench:predictor:end -->"
#: the uttg-smooth preset without its predictor (same grid, smoothing and limits handling)
SMOOTH_WITHOUT_KF = GeneratorSettings(mode="smooth", predict=False).method_spec()
PAIRS = [(SMOOTH_WITHOUT_KF, "uttg-smooth"), ("uttg-rapid", "uttg-rapid+kf"), ("uttg-precise", "uttg-precise+kf")]
LABELS = {SMOOTH_WITHOUT_KF: "uttg-smooth without KF"}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--input", required=True, type=Path)
    parser.add_argument("--rate-in", type=float, default=25.0)
    parser.add_argument("--rate-out", type=float, default=200.0)
    parser.add_argument("--delays-ms", default="0,40,80")
    parser.add_argument("--episodes", type=int, default=None, help="use only the first N episodes")
    parser.add_argument("--out", type=Path, default=Path("docs/predictor_study.png"))
    parser.add_argument(
        "--pairs", default=",".join(f"{a}/{b}" for a, b in PAIRS), help="comma-separated WITHOUT/WITH method pairs"
    )
    parser.add_argument("--readme", type=Path, default=None)
    args = parser.parse_args()

    robot = load_robot("aloha")
    episodes = load_joint_stream(args.input)[: args.episodes]
    pairs = [tuple(p.split("/")) for p in args.pairs.split(",")]
    methods = list(dict.fromkeys(m for pair in pairs for m in pair))
    delays = [float(d) for d in args.delays_ms.split(",")]
    rows = {}
    for delay in delays:
        bench = benchmark(
            episodes,
            methods,
            args.rate_in,
            args.rate_out,
            robot.action_limits(),
            np.asarray(robot.arm_indices),
            delay_s=delay / 1000.0,
            progress=True,
            groups=robot.actuator_groups,
        )
        rows[delay] = bench.results
    lines = [
        f"Measured {datetime.date.today().isoformat()} (`scripts/predictor_study.py`, {len(episodes)} dev episodes, "
        f"{args.rate_in:g} Hz in, {args.rate_out:g} Hz out, ALOHA limits).",
        "",
        "| delay [ms] | mode | error at lag 0 without / with KF [mrad] | reduction | MAV without / with KF [rad/s²] | MAV ratio |",
        "|---|---|---|---|---|---|",
    ]
    for delay, res in rows.items():
        for plain, predicted in pairs:
            e0, e1 = res[plain]["tracking_error_lag0"], res[predicted]["tracking_error_lag0"]
            m0, m1 = res[plain]["mav"], res[predicted]["mav"]
            lines.append(
                f"| {delay:g} | {LABELS.get(plain, plain)} → {predicted} | {1000 * e0:.2f} / {1000 * e1:.2f} | "
                f"{100 * (1 - e1 / e0):.0f} % | {m0:.3f} / {m1:.3f} | {m1 / m0:.2f} |"
            )
    text = "\n".join(lines)
    print(text)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_e, ax_m) = plt.subplots(1, 2, figsize=(10, 4))
    for name in methods:
        label = LABELS.get(name, name)
        ax_e.plot(delays, [1000 * rows[d][name]["tracking_error_lag0"] for d in delays], "o-", label=label)
        ax_m.plot(delays, [rows[d][name]["mav"] for d in delays], "o-", label=label)
    ax_e.set_xlabel("transport delay [ms]")
    ax_e.set_ylabel("error at lag 0 [mrad]")
    ax_m.set_xlabel("transport delay [ms]")
    ax_m.set_ylabel("MAV of acceleration [rad/s²]")
    for ax in (ax_e, ax_m):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Kalman predictor against transport delay (ALOHA dev recordings)")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    if args.readme:
        readme = args.readme.read_text()
        if START not in readme or END not in readme:
            print(f"{args.readme} has no {START} ... {END} markers", file=sys.stderr)
            return 2
        block = f"{START}\n{text}\n\n![predictor study]({args.out.as_posix()})\n{END}"
        args.readme.write_text(re.sub(re.escape(START) + ".*?" + re.escape(END), block, readme, flags=re.S))
    return 0


if __name__ == "__main__":
    sys.exit(main())
