"""The success table of docs/simulations.md: every method at several input rates on a recordings file, one run.

    uv run python scripts/bench_success.py --input ../shared/data/aloha_transfer_cube_human_dev.npz \\
        [--rates 10,5] [--rate-out 200] [--methods ...] [--markdown results.md] [--json results.json]

Also checks the issue's targets (UTTG at 10 Hz >= 0.95 x replay and >= linear; at 5 Hz >= 0.9 x replay).
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

from uttg_collect.cli.evaluate_success import DEFAULT_METHODS
from uttg_collect.evaluation.success import REPLAY, SuccessBenchmark, load_recordings, report_dict

UTTG_PREFIX = "uttg"
TARGETS = {10.0: 0.95, 5.0: 0.9}  # input rate -> required fraction of replay's success rate


def markdown(task: str, rate_out: float, runs: dict[float, dict], seconds: float) -> str:
    methods = list(next(iter(runs.values()))["results"])
    header = "| method | " + " | ".join(f"{rate:g} Hz in" for rate in runs) + " |"
    lines = [
        f"Task `{task}`, output {rate_out:g} Hz; success = episodes reaching reward 4 (mean max reward).",
        "",
        header,
        "|" + "---|" * (len(runs) + 1),
    ]
    for method in methods:
        cells = []
        for run in runs.values():
            s = run["results"][method]
            cells.append(f"{s['successes']}/{s['episodes']} = {s['success_rate']:.0%} ({s['mean_max_reward']:.2f})")
        label = f"{method} (50 Hz, native)" if method == REPLAY else method
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", f"Wall time for the whole table: {seconds:.0f} s."]
    return "\n".join(lines)


def check_targets(runs: dict[float, dict]) -> list[str]:
    notes = []
    for rate, fraction in TARGETS.items():
        if rate not in runs:
            continue
        results = runs[rate]["results"]
        replay = results.get(REPLAY, {}).get("success_rate")
        linear = results.get("linear", {}).get("success_rate", 0.0)
        for method, s in results.items():
            if not method.startswith(UTTG_PREFIX) or replay is None:
                continue
            ok = s["success_rate"] >= fraction * replay and (rate != 10.0 or s["success_rate"] >= linear)
            extra = " and >= linear" if rate == 10.0 else ""
            notes.append(
                f"{method} @ {rate:g} Hz: {s['success_rate']:.0%} vs target {fraction:.2f} x replay "
                f"({fraction * replay:.0%}){extra}: {'OK' if ok else 'MISSED'}"
            )
    return notes


def main() -> None:
    logging.basicConfig(level=logging.WARNING)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--input", type=Path, required=True)
    parser.add_argument("--task", default="aloha_transfer_cube")
    parser.add_argument("--rates", default="10,5")
    parser.add_argument("--rate-out", type=float, default=200.0)
    parser.add_argument("--methods", default=DEFAULT_METHODS)
    parser.add_argument("--markdown", type=Path, default=None)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    rates = [float(r) for r in args.rates.split(",")]
    methods = [m for m in args.methods.split(",") if m]
    bench = SuccessBenchmark(args.task, load_recordings(args.input), methods, args.rate_out)
    started = time.perf_counter()
    try:
        runs = {rate: report_dict(rate, args.rate_out, bench.run(rate)) for rate in rates}
    finally:
        bench.close()
    table = markdown(args.task, args.rate_out, runs, time.perf_counter() - started)
    notes = check_targets(runs)
    print(table + "\n\n" + "\n".join(notes))
    if args.markdown:
        args.markdown.write_text(table + "\n\n" + "\n".join(f"- {n}" for n in notes) + "\n")
    if args.json:
        args.json.write_text(json.dumps({"rate_out": args.rate_out, "runs": list(runs.values())}, indent=2) + "\n")


if __name__ == "__main__":
    main()
