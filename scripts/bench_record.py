"""Recording benchmarks: scripted task success through IK + UTTG, and recording throughput.

    uv run python scripts/bench_record.py [--seeds 20] [--method uttg-smooth] [--json out.json]
    uv run python scripts/bench_record.py --skip-success --throughput-episodes 3

- success: the scripted operator (default noise) solves ALOHA transfer cube and Franka pick-and-lift on the
  simulated clock for seeds 0..N-1, no cameras; reported per robot with the failures' reasons.
- throughput: ``uttg-record``'s pipeline writing a LeRobot dataset with one 640x480 camera at 50 fps (ALOHA
  top), simulated seconds per wall second over whole episodes including each episode's save.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")

import uttg_collect.envs  # noqa: F401  (headless GL before mujoco)
from uttg_collect.pipeline.episode import EpisodeSpec
from uttg_collect.pipeline.episode_loop import run_episode
from uttg_collect.pipeline.rig import Rig, RigConfig
from uttg_collect.settings import GeneratorSettings
from uttg_collect.sources.scripted.operator import ScriptedSource


def success(robot: str, seeds: int, method: str, rate_out: float) -> dict:
    from tqdm import tqdm

    rig = Rig(
        RigConfig(robot=robot, generator=GeneratorSettings(method=method, rate_out=rate_out), cameras=()),
        ScriptedSource(25.0),
    )
    rig.open_source(lambda: 0.0)
    results = []
    started = time.perf_counter()
    try:
        for seed in tqdm(range(seeds), desc=f"{robot} success", unit="ep"):
            r = run_episode(rig, EpisodeSpec(seed, seed, 25.0))
            results.append(
                {
                    "seed": seed,
                    "success": r.success,
                    "max_reward": r.max_reward,
                    "reason": r.reason,
                    "rejected_plans": r.follower_stats.get("rejected_plans"),
                    "wall_s": r.wall_s,
                }
            )
    finally:
        rig.close()
    ok = sum(r["success"] for r in results)
    return {
        "robot": robot,
        "env": rig.env_name,
        "method": method,
        "seeds": seeds,
        "successes": ok,
        "success_rate": ok / seeds,
        "wall_s": time.perf_counter() - started,
        "failures": [r for r in results if not r["success"]],
    }


def throughput(episodes: int, method: str, vcodec: str, vpreset: str | None, rate_out: float) -> dict:
    from uttg_collect.dataset.writer import DatasetRecorder, DatasetSpec
    from uttg_collect.pipeline.session import RecordingSession, SessionSettings

    tmp = Path(tempfile.mkdtemp(prefix="uttg_bench_"))
    rig = Rig(
        RigConfig(
            robot="aloha",
            generator=GeneratorSettings(method=method, rate_out=rate_out),
            fps=50,
            cameras=("top",),
            width=640,
            height=480,
        ),
        ScriptedSource(25.0),
    )
    try:
        recorder = DatasetRecorder(
            DatasetSpec(
                "local/bench",
                tmp / "ds",
                50,
                "aloha",
                tuple(rig.robot.action_names),
                ("top",),
                480,
                640,
                "bench",
                vcodec=vcodec,
                vpreset=vpreset,
            )
        )
        session = RecordingSession(
            rig, SessionSettings(num_episodes=episodes, episode_time_s=14.0, progress=False), recorder
        )
        started, cpu_started = time.perf_counter(), time.process_time()
        summary = session.run()
        wall, cpu = time.perf_counter() - started, time.process_time() - cpu_started
        recorder.close()
        sim = sum(r.sim_s for r in summary.results)
        frames = sum(r.frames for r in summary.results)
        size_mb = sum(p.stat().st_size for p in (tmp / "ds").rglob("*") if p.is_file()) / 1e6
    finally:
        rig.close()
        shutil.rmtree(tmp, ignore_errors=True)
    return {
        "episodes": episodes,
        "camera": "top 640x480",
        "fps": 50,
        "vcodec": vcodec,
        "vpreset": vpreset,
        "method": method,
        "sim_s": sim,
        "wall_s": wall,
        "cpu_s": cpu,
        "cpu_s_per_sim_s": cpu / sim,
        "frames": frames,
        "realtime_factor": sim / wall,
        "loop_realtime_factor": [r.realtime_factor for r in summary.results],
        "dataset_mb": size_mb,
        "successes": summary.successes,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--robots", default="aloha,franka")
    parser.add_argument("--method", default="uttg-smooth")
    parser.add_argument("--rate-out", type=float, default=200.0)
    parser.add_argument("--throughput-episodes", type=int, default=2)
    parser.add_argument("--vcodec", default="h264")
    parser.add_argument("--vpreset", default="veryfast", help="'none' for the codec's default")
    parser.add_argument("--skip-success", action="store_true")
    parser.add_argument("--skip-throughput", action="store_true")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    report: dict = {
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "load_avg": os.getloadavg()},
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }
    if not args.skip_success:
        report["success"] = [success(r, args.seeds, args.method, args.rate_out) for r in args.robots.split(",")]
        for s in report["success"]:
            print(
                f"{s['robot']:7s} {s['env']:22s} {s['method']}: {s['successes']}/{s['seeds']} "
                f"({100 * s['success_rate']:.0f} %) in {s['wall_s']:.0f} s"
            )
    if not args.skip_throughput:
        preset = None if args.vpreset.lower() == "none" else args.vpreset
        t = report["throughput"] = throughput(args.throughput_episodes, args.method, args.vcodec, preset, args.rate_out)
        print(
            f"throughput: {t['sim_s']:.1f} sim s in {t['wall_s']:.1f} wall s = {t['realtime_factor']:.2f}x real time "
            f"(one 640x480 camera at 50 fps, {t['vcodec']}, {t['frames']} frames, {t['dataset_mb']:.1f} MB); "
            f"{t['cpu_s_per_sim_s']:.2f} CPU s per sim s"
        )
    report["machine"]["load_avg_end"] = os.getloadavg()
    if args.json:
        args.json.write_text(json.dumps(report, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
