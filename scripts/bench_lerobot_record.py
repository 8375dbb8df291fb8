"""Frames per episode of stock ``lerobot-record`` on the simulated ALOHA, and where the loop's time goes.

    uv run python scripts/bench_lerobot_record.py [--runs 3] [--seconds 5] [--fps 30] [--stock] [-- EXTRA ARGS]

Each run records one episode with the README's recipe (scripted operator, default 640x480 ``top`` camera) into
a fresh temporary dataset and prints the frame count (``fps * seconds`` when the loop keeps up) and the load
average. Without ``--stock`` the run happens in a child Python that wraps LeRobot's loop calls with timers
(``get_observation``, ``get_action``, ``send_action``, ``add_frame``, ``precise_sleep``) and prints the mean
and p90 per iteration of each, so a slow loop shows where its 1/fps budget went. ``--stock`` runs the
``lerobot-record`` executable itself (no wrappers): the target's measurement.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

#: child program: wrap the loop's calls with timers, run lerobot-record's main, dump the timings as JSON
_INSTRUMENTED = r"""
import json, sys, time
from collections import defaultdict
import lerobot.scripts.lerobot_record as rec
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from uttg_collect.lerobot_plugin.sim_robot import UttgSimRobot
from uttg_collect.lerobot_plugin.uttg import Uttg

out, argv = sys.argv[1], sys.argv[2:]
times = defaultdict(list)

def timed(name, fn):
    def wrapper(*args, **kwargs):
        t0, c0, p0 = time.perf_counter(), time.thread_time(), time.process_time()
        try:
            return fn(*args, **kwargs)
        finally:
            times[name].append(time.perf_counter() - t0)
            times[name + ".cpu"].append(time.thread_time() - c0)
            times[name + ".process_cpu"].append(time.process_time() - p0)
    return wrapper

UttgSimRobot.get_observation = timed("get_observation", UttgSimRobot.get_observation)
UttgSimRobot.send_action = timed("send_action", UttgSimRobot.send_action)
Uttg.get_action = timed("get_action", Uttg.get_action)
LeRobotDataset.add_frame = timed("add_frame", LeRobotDataset.add_frame)
rec.precise_sleep = timed("precise_sleep", rec.precise_sleep)
rec.record_loop = timed("record_loop", rec.record_loop)
sys.argv = ["lerobot-record", *argv]
rec.main()
with open(out, "w") as f:
    json.dump(times, f)
"""

CALLS = ("get_observation", "get_action", "send_action", "add_frame", "precise_sleep")


def recipe(root: Path, seconds: float, fps: int) -> list[str]:
    return [
        "--robot.type=uttg_sim_aloha",
        "--teleop.type=uttg",
        "--teleop.source.type=scripted",
        "--dataset.repo_id=local/demo",
        f"--dataset.root={root}",
        "--dataset.num_episodes=1",
        f"--dataset.episode_time_s={seconds:g}",
        "--dataset.single_task=transfer the cube",
        "--dataset.push_to_hub=false",
        f"--dataset.fps={fps}",
        f"--robot.fps={fps}",
    ]


def frames(root: Path) -> int:
    return int(json.loads((root / "meta" / "info.json").read_text())["total_frames"])


def breakdown(times: dict[str, list[float]], fps: int) -> str:
    """One line per call: mean and p90 in ms per loop iteration; the loop itself (with dataset writing) last."""
    import numpy as np

    n = len(times.get("send_action", [])) or 1
    parts = []
    for name in CALLS:
        values = np.asarray(times.get(name, [0.0])) * 1e3
        parts.append(f"{name} {values.sum() / n:.1f} (p90 {np.percentile(values, 90):.1f}, max {values.max():.0f})")
    busy = sum(np.sum(times.get(name, [0.0])) for name in CALLS if name != "precise_sleep") * 1e3 / n
    loop = np.sum(times.get("record_loop", [0.0])) * 1e3 / n
    rest = loop - busy - np.sum(times.get("precise_sleep", [0.0])) * 1e3 / n
    cpu = ", ".join(f"{name} {np.sum(times.get(name + '.cpu', [0.0])) * 1e3 / n:.1f}" for name in CALLS[:4])
    process = np.sum(times.get("record_loop.process_cpu", [0.0])) * 1e3 / n
    first = ", ".join(f"{name} {1e3 * times.get(name, [0.0])[0]:.0f}" for name in CALLS[:3])
    return (
        f"  wall ms/iteration (budget {1e3 / fps:.1f}): " + ", ".join(parts) + f"; rest of the loop {rest:.1f}\n"
        f"  first call [ms]: {first}\n"
        f"  CPU ms/iteration, loop thread: {cpu}; whole process (render worker, image writers): {process:.1f}"
    )


def run_once(args: argparse.Namespace, extra: list[str]) -> None:
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    with tempfile.TemporaryDirectory(prefix="bench_lerobot_record_") as tmp:
        root = Path(tmp) / "demo"
        argv = recipe(root, args.seconds, args.fps) + extra
        load = os.getloadavg()[0]
        timings = Path(tmp) / "times.json"
        if args.stock:
            cmd = [str(Path(sys.executable).with_name("lerobot-record")), *argv]
        else:
            cmd = [sys.executable, "-c", _INSTRUMENTED, str(timings), *argv]
        result = subprocess.run(cmd, env=env, cwd=tmp, capture_output=True, text=True)
        if result.returncode != 0:
            sys.stderr.write(result.stderr[-3000:])
            raise SystemExit(f"lerobot-record failed with code {result.returncode}")
        n = frames(root)
        print(
            f"{n} frames of {args.fps * args.seconds:g} ({n / (args.fps * args.seconds):.1%}), "
            f"load {load:.2f} -> {os.getloadavg()[0]:.2f}",
            flush=True,
        )
        if not args.stock:
            print(breakdown(json.loads(timings.read_text()), args.fps), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--fps", type=int, default=30)
    parser.add_argument("--stock", action="store_true", help="run the lerobot-record executable, no timers")
    args, extra = parser.parse_known_args()
    extra = [a for a in extra if a != "--"]
    for _ in range(args.runs):
        run_once(args, extra)


if __name__ == "__main__":
    main()
