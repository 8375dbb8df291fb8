"""MAV against latency for every method, per input condition and rate: table, JSON and one PNG per case.

Each case is ``CONDITION@RATE`` with an optional ``+DELAYms`` (a constant transport delay on top, e.g.
``clean@25+80ms``). Methods run through ``uttg-evaluate stream``'s own machinery (``evaluation.conditions``,
``evaluation.stream``); One Euro is drawn as a curve over its sweep, and where the input is a regular
sender-stamped grid at an integer rate ratio, the causal-LTI frontier of ``scripts/study_causal_bound.py``.

    uv run python scripts/bench_pareto.py --input <recordings.npz> --readme docs/benchmarks.md --png-dir docs
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_stream import machine

from uttg_collect.evaluation.conditions import resolve_condition
from uttg_collect.evaluation.conditions.prepare import prepare
from uttg_collect.evaluation.plots import plot_pareto
from uttg_collect.evaluation.recording import load_joint_stream
from uttg_collect.evaluation.stream import MAX_LAG_S, benchmark
from uttg_collect.kinematics.robot_config import load_robot

ONE_EURO = [f"oneeuro:min_cutoff={c:g}:beta={b:g}" for c in (0.3, 1.0, 3.0) for b in (4, 16, 64, 256)]
METHODS = ["linear", "lerobot-linear", "ruckig", *ONE_EURO, "uttg-smooth", "uttg-fast"]
CASES = "clean@10,clean@25,clean@25+80ms,leader-usb@25,phone-wifi@30,vr-wifi@72,vision-hand@30"
START, END = "<!-- bench:pareto:start -->", "<!-- bench:pareto:end -->"


def parse_case(text: str) -> tuple[str, float, float]:
    """``name@rate[+Nms]`` → (condition name, rate [Hz], extra delay [s])."""
    m = re.fullmatch(r"([a-z-]+)@([0-9.]+)(?:\+([0-9.]+)ms)?", text.strip())
    if not m:
        raise SystemExit(f"case {text!r}: write CONDITION@RATE or CONDITION@RATE+DELAYms, e.g. clean@25+80ms")
    return m.group(1), float(m.group(2)), float(m.group(3) or 0.0) / 1000.0


def lti_frontier(episodes, joints, rate, rate_out, limits, delays, betas, extra=()) -> list[tuple[float, float]]:
    """Lower envelope (latency ms, MAV) of the best causal linear up-samplers (study_causal_bound's fit).

    ``delays`` are design delays in input periods; ``extra`` adds measured points of methods that are
    themselves causal linear filters (``linear``, ``lerobot-linear``), so the envelope is never above them.
    """
    import study_causal_bound as bound

    prob = bound.Problem(episodes, joints, rate, rate_out, taps=12, target="raw", smooth_lam=1e-5)
    pts = list(extra)
    for periods in delays:
        for beta in betas:
            r = prob.score(prob.solve(int(round(periods * rate_out / rate)), beta, 0.0), limits, joints)
            pts.append((r["latency_ms"], r["mav"]))
    pts.sort()
    front, best = [], np.inf
    for lat, mav in pts:  # keep only points no faster point beats on MAV
        if mav < best:
            front.append((lat, mav))
            best = mav
    return front


def latency(ms: float) -> str:
    """The latency cell; at the search bound the output is no delayed copy of the input, which the cell says."""
    return f"≥ {1000 * MAX_LAG_S:.0f} (search bound)" if ms >= 1000 * MAX_LAG_S - 0.05 else f"{ms:.1f}"


def case_table(case: str, res: dict) -> list[str]:
    base = res["linear"]
    rows = []
    for name, r in res.items():
        rows.append(
            f"| {case} | {name} | {r['mav']:.3f} | {r['mav'] / base['mav']:.2f} | {r['jerk_rms']:.0f} | "
            f"{latency(r['latency_ms'])} | {1000 * r['tracking_error']:.2f} | {1000 * r['tracking_error_feasible']:.2f} | "
            f"{1000 * r['tracking_error_lag0_feasible']:.2f} | {r['limit_violations']} |"
        )
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--input", required=True, type=Path, help="joint recording .npz (timestamp, action, episode_index)"
    )
    parser.add_argument("--cases", default=CASES)
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--rate-out", type=float, default=200.0)
    parser.add_argument("--episodes", type=int, default=None, help="use only the first N episodes")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--stamps",
        choices=("sender", "arrival", "device"),
        default=None,
        help="override every case's stamps (device: the WebXR clock handshake over the same link)",
    )
    parser.add_argument(
        "--noise-mm", type=float, default=None, help="override the pose conditions' position noise (1 sigma, mm)"
    )
    parser.add_argument(
        "--noise-deg", type=float, default=None, help="override the pose conditions' rotation noise (1 sigma, deg)"
    )
    parser.add_argument(
        "--reader",
        choices=("newest", "every"),
        default=None,
        help="override how messages released together are read (newest wins, or every one)",
    )
    parser.add_argument(
        "--frontier-delays",
        default="0,0.25,0.5,0.75,1,1.5,2,2.5",
        help="design delays of the LTI fits, in input periods",
    )
    parser.add_argument("--frontier-betas", default="1e5,1e6,1e7,1e8")
    parser.add_argument("--no-frontier", action="store_true")
    parser.add_argument("--png-dir", type=Path, default=None, help="write pareto_<case>.png here")
    parser.add_argument("--readme", type=Path, default=None, help="replace the table between the bench:pareto markers")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--date", default=None, help="date printed with the table (default today)")
    parser.add_argument(
        "--reuse",
        type=Path,
        default=None,
        help="a --json of an earlier run: take the methods' results of its cases from it, "
        "recompute only the curves, table and PNGs",
    )
    args = parser.parse_args()

    import datetime

    robot = load_robot("aloha")
    limits, joints = robot.action_limits(), np.asarray(robot.arm_indices)
    loaded = load_joint_stream(args.input)[: args.episodes]
    methods = [m for m in args.methods.split(",") if m]
    delays = [float(x) for x in args.frontier_delays.split(",")]
    reused = json.loads(args.reuse.read_text()) if args.reuse else {}
    betas = [float(x) for x in args.frontier_betas.split(",")]
    frontiers: dict[float, list] = {}
    out: dict[str, dict] = {}
    rows: list[str] = []
    for case in args.cases.split(","):
        name, rate, extra = parse_case(case)
        cond = resolve_condition(
            name,
            seed=args.seed,
            stamps=args.stamps,
            reader=args.reader,
            noise_mm=args.noise_mm,
            noise_deg=args.noise_deg,
        )
        if extra:
            cond = dataclasses.replace(cond, delay_s=cond.delay_s + extra)
        if case in reused:
            res = reused[case]["results"]
        else:
            prep = prepare(robot, loaded, False, cond, rate)
            res = benchmark(
                prep.episodes,
                methods,
                rate,
                args.rate_out,
                limits,
                joints,
                cond.delay_s if cond.is_clean else 0.0,
                progress=True,
                groups=robot.actuator_groups,
                inputs=prep.inputs,
                truths=prep.truths,
            ).results
            for r in res.values():
                r.update(prep.summary)
        curves: dict[str, list] = {}
        for cutoff in sorted({m.split(":")[1] for m in res if m.startswith("oneeuro")}):
            sweep = [m for m in res if m.startswith("oneeuro") and m.split(":")[1] == cutoff]
            curves[f"oneeuro {cutoff.replace('=', ' ')}, beta sweep"] = [
                (res[m]["latency_ms"], res[m]["mav"]) for m in sweep
            ]
        ratio = args.rate_out / rate
        regular = cond.space == "joint" and cond.stamps == "sender" and cond.noise_mrad == 0 and cond.loss == 0
        if not args.no_frontier and regular and abs(ratio - round(ratio)) < 1e-9:
            if rate not in frontiers:
                # linear and, at an integer ratio, LeRobot's interpolator (linear one tick earlier) are LTI too
                lti = [
                    (res[m]["latency_ms"] - 1000.0 * cond.delay_s, res[m]["mav"])
                    for m in ("linear", "lerobot-linear")
                    if m in res
                ]
                frontiers[rate] = lti_frontier(loaded, joints, rate, args.rate_out, limits, delays, betas, lti)
            shift = 1000.0 * cond.delay_s
            label = "causal-LTI frontier" + (f" (+{shift:g} ms delay)" if shift else "")
            curves[label] = [(lat + shift, mav) for lat, mav in frontiers[rate]]
        out[case] = {
            "condition": name,
            "rate_in": rate,
            "delay_ms": 1000.0 * cond.delay_s,
            "results": res,
            "curves": curves,
        }
        rows += case_table(case, res)
        if args.png_dir:
            args.png_dir.mkdir(parents=True, exist_ok=True)
            slug = case.replace("@", "_").replace("+", "_").replace(".", "p")
            points = {m: (r["latency_ms"], r["mav"]) for m, r in res.items()}
            plot_pareto(
                args.png_dir / f"pareto_{slug}.png",
                f"{case}: {len(loaded)} dev episodes, {args.rate_out:g} Hz out",
                points,
                curves,
            )
        print(f"{case} done", file=sys.stderr, flush=True)
    date = args.date or datetime.date.today().isoformat()
    text = "\n".join(
        [
            f"Measured {date} on {machine()} (`scripts/bench_pareto.py`, {len(loaded)} dev episodes, output "
            f"{args.rate_out:g} Hz, 12 arm joints, seed {args.seed}).",
            "",
            "| case | method | MAV [rad/s²] | MAV × linear | jerk RMS [rad/s³] | latency [ms] | error [mrad] | "
            "error feasible [mrad] | lag-0 error feasible [mrad] | limit violations |",
            "|---|---|---|---|---|---|---|---|---|---|",
            *rows,
        ]
    )
    print(text)
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    if args.readme:
        readme = args.readme.read_text()
        if START not in readme or END not in readme:
            print(f"{args.readme} has no {START} ... {END} markers", file=sys.stderr)
            return 2
        readme = re.sub(
            re.escape(START) + ".*?" + re.escape(END), lambda _: START + "\n" + text + "\n" + END, readme, flags=re.S
        )
        args.readme.write_text(readme)
    return 0


if __name__ == "__main__":
    sys.exit(main())
