"""uttg-rerecord scaling: 1 worker and 2 workers side by side on the same input, and the frame-for-frame check.

    uv run python scripts/bench_rerecord.py ../shared/data/aloha_transfer_cube_human_dev.npz
    uv run python scripts/bench_rerecord.py DATASET_ROOT --episodes 4 --tasks4 --json bench.json

Runs ``uttg-rerecord`` (a fresh process each time, as a user would) with ``--engine.workers 1`` (1 task) and
``--engine.workers 2`` (2 tasks), and with ``--tasks4`` also 2 workers on 4 tasks (the simulated cluster),
no cameras unless ``--video``; prints each wall time (launch to merged and checked), the speed-up, the mean
time of one episode inside a task (higher with 2 workers than with 1: they did not get a core each), how many
cores the whole machine was busy meanwhile (/proc/stat: ours and anyone else's), the load average before
and after, and whether every merged dataset equals the 1-worker one
(:func:`uttg_collect.rerecord.compare.compare_datasets`).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _run(input_args: list[str], root: Path, workers: int, tasks: int, extra: list[str]) -> tuple[float, float]:
    cmd = [
        sys.executable,
        "-m",
        "uttg_collect.cli.rerecord",
        *input_args,
        "--dataset.root",
        str(root),
        "--engine.workers",
        str(workers),
        "--engine.tasks",
        str(tasks),
        "--progress",
        "false",
        "--log_level",
        "WARNING",
        *extra,
    ]
    started, busy0 = time.perf_counter(), _machine_busy_s()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall, busy = time.perf_counter() - started, _machine_busy_s() - busy0
    if done.returncode not in (0, 1):
        sys.stderr.write(done.stdout[-3000:] + done.stderr[-3000:])
        raise SystemExit(f"uttg-rerecord exited {done.returncode}")
    print(done.stdout.strip().split("\n\n")[-1] if done.stdout.strip() else "", flush=True)
    return wall, busy


def _machine_busy_s() -> float:
    """CPU seconds the whole machine has been busy (every process, ours and anyone else's: /proc/stat)."""
    fields = [int(v) for v in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    idle = fields[3] + fields[4]  # idle + iowait
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def _episode_s(root: Path) -> float:
    """Mean wall time of one episode inside the tasks (from the shards' summaries)."""
    times = []
    for path in (root.with_name(root.name + ".work") / "shards").glob("*.shard.json"):
        times += [row["wall_s"] for row in json.loads(path.read_text())["rows"]]
    return sum(times) / len(times) if times else float("nan")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("input", type=Path, help=".npz stream or LeRobot dataset root")
    parser.add_argument("--episodes", type=int, default=None, help="the first N source episodes (default all)")
    parser.add_argument("--video", action="store_true", help="render the robot's cameras (default: none)")
    parser.add_argument("--tasks4", action="store_true", help="also 2 workers on 4 tasks (the simulated cluster)")
    parser.add_argument("--keep", type=Path, default=None, help="keep the datasets here (default: a temp dir)")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    os.environ.setdefault("MUJOCO_GL", "egl")
    from uttg_collect.rerecord.compare import compare_datasets

    flag = "--input.path" if args.input.suffix == ".npz" else "--input.root"
    input_args = [flag, str(args.input)]
    if args.episodes:
        input_args += ["--input.episodes", json.dumps(list(range(args.episodes)))]
    extra = [] if args.video else ["--no-video"]
    base = args.keep or Path(tempfile.mkdtemp(prefix="bench_rerecord_"))
    runs = [("1 worker, 1 task", 1, 1), ("2 workers, 2 tasks", 2, 2)] + (
        [("2 workers, 4 tasks", 2, 4)] if args.tasks4 else []
    )
    load_before = os.getloadavg()
    results = []
    for name, workers, tasks in runs:
        root = base / f"w{workers}_t{tasks}"
        for path in (root, root.with_name(root.name + ".work")):
            shutil.rmtree(path, ignore_errors=True)
        print(f"== {name}", flush=True)
        wall, busy = _run(input_args, root, workers, tasks, extra)
        results.append(
            {
                "run": name,
                "workers": workers,
                "tasks": tasks,
                "wall_s": wall,
                "machine_busy_cores": busy / wall,
                "episode_s": _episode_s(root),
                "root": str(root),
            }
        )
    load_after = os.getloadavg()
    reference = Path(results[0]["root"])
    for r in results[1:]:
        r["differences"] = compare_datasets(reference, r["root"])
    one = results[0]["wall_s"]
    print(
        f"\nmachine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
        f"load average before {load_before[0]:.2f}, after {load_after[0]:.2f}"
    )
    for r in results:
        same = (
            ""
            if "differences" not in r
            else (
                "  equal to 1 worker frame for frame" if not r["differences"] else f"  DIFFERS: {r['differences'][:5]}"
            )
        )
        print(
            f"{r['run']:>20}: {r['wall_s']:7.1f} s  speed-up {one / r['wall_s']:.2f}x  "
            f"({r['episode_s']:.2f} s per episode in a task; machine {r['machine_busy_cores']:.2f} cores busy){same}"
        )
    if args.json:
        args.json.write_text(
            json.dumps({"load_before": load_before, "load_after": load_after, "runs": results}, indent=2)
        )
    if args.keep is None:
        shutil.rmtree(base, ignore_errors=True)
    return 0 if all(not r.get("differences") for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
