"""IK benchmark (issue 3 targets): solve time, accuracy on reachable streams, safety on unreachable targets.

  uv run python scripts/bench_ik.py [--robot aloha franka] [--recording PATH.npz] [--json out.json]

Reachable stream: FK of a smooth in-limit joint trajectory sampled at 25 Hz (and, with ``--recording``, of
the human leader joints of an ALOHA recording, subsampled to 25 Hz), solved sample by sample with warm start.
Unreachable: 1,000 random poses 1.5-4.5 m outside the workspace with random orientations, fed as a stream;
counts NaNs and joint steps beyond velocity limit x dt. Timing is wall-clock per ``PoseIK.solve`` call
(validation, all iterations and residual computation included), plus this thread's CPU time per call:
on a shared machine wall-clock tails include preemption by other processes, CPU time does not.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from uttg_collect.kinematics import RobotConfig, load_robot
from uttg_collect.kinematics.ik import PoseIK
from uttg_collect.kinematics.pose import pose_from_xyz_rpy

RATE = 25.0


def smooth_actions(robot: RobotConfig, seconds: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, 1.0 / RATE)
    actions = np.tile(robot.home_action, (len(t), 1))
    for i in robot.arm_indices:
        for _ in range(3):  # a few incommensurate sines per joint
            actions[:, i] += 0.15 * np.sin(2 * np.pi * rng.uniform(0.05, 0.5) * t + rng.uniform(0, 2 * np.pi))
    lim = robot.action_limits()
    return np.clip(actions, lim.lower + 0.05, lim.upper - 0.05)


def recorded_actions(path: Path) -> list[np.ndarray]:
    data = np.load(path)
    actions, episodes = data["action"].astype(float), data["episode_index"]
    step = max(1, int(round(float(data["fps"]) / RATE)))
    return [actions[episodes == e][::step] for e in np.unique(episodes)]


def run_stream(ik: PoseIK, actions: np.ndarray) -> dict[str, list[float]]:
    targets = ik.forward(actions)
    ik.reset(actions[0])
    out: dict[str, list[float]] = {"ms": [], "cpu_ms": [], "pos_mm": [], "rot_deg": [], "iterations": []}
    for k in range(len(actions)):
        t0, c0 = time.perf_counter(), time.thread_time()
        res = ik.solve(targets[k], dt=1.0 / RATE)
        out["cpu_ms"].append((time.thread_time() - c0) * 1e3)
        out["ms"].append((time.perf_counter() - t0) * 1e3)
        out["pos_mm"].append(res.pos_err_mm)
        out["rot_deg"].append(res.rot_err_deg)
        out["iterations"].append(res.iterations)
    return out


def run_unreachable(ik: PoseIK, robot: RobotConfig, n: int = 1000) -> dict[str, float]:
    rng = np.random.default_rng(42)
    lim = robot.joint_limits()
    cols = list(robot.arm_joint_indices)
    dt = 1.0 / RATE
    ik.reset()
    q_prev = ik.q
    nan = violations = 0
    residual = []
    ms = []
    for _ in range(n):
        poses = []
        for _ in robot.end_effectors:
            direction = rng.normal(size=3)
            direction /= np.linalg.norm(direction)
            poses.append(pose_from_xyz_rpy(direction * rng.uniform(1.5, 4.5), rng.uniform(-np.pi, np.pi, 3)))
        t0 = time.perf_counter()
        res = ik.solve(np.stack(poses), dt=dt)
        ms.append((time.perf_counter() - t0) * 1e3)
        nan += int(not np.isfinite(res.q).all())
        step = np.abs(res.q[cols] - q_prev[cols])
        violations += int(np.any(step > lim.velocity[cols] * dt * (1 + 1e-9)))
        violations += int(np.any(res.q < lim.lower - 1e-9) or np.any(res.q > lim.upper + 1e-9))
        residual.append(res.pos_err_mm)
        q_prev = res.q
    return {
        "n": n,
        "nan": nan,
        "velocity_or_limit_violations": violations,
        "residual_mm_min": float(np.min(residual)),
        "ms_p99": float(np.percentile(ms, 99)),
    }


def summarize(stream: dict[str, list[float]]) -> dict[str, float]:
    return {
        "samples": len(stream["ms"]),
        "ms_p50": float(np.percentile(stream["ms"], 50)),
        "ms_p99": float(np.percentile(stream["ms"], 99)),
        "ms_max": float(np.max(stream["ms"])),
        "cpu_ms_p50": float(np.percentile(stream["cpu_ms"], 50)),
        "cpu_ms_p99": float(np.percentile(stream["cpu_ms"], 99)),
        "pos_err_mm_p95": float(np.percentile(stream["pos_mm"], 95)),
        "pos_err_mm_max": float(np.max(stream["pos_mm"])),
        "rot_err_deg_p95": float(np.percentile(stream["rot_deg"], 95)),
        "rot_err_deg_max": float(np.max(stream["rot_deg"])),
        "iterations_mean": float(np.mean(stream["iterations"])),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", nargs="+", default=["aloha", "franka"])
    parser.add_argument("--seconds", type=float, default=120.0, help="length of the synthetic stream")
    parser.add_argument("--recording", type=Path, help="ALOHA .npz with action/episode_index/fps (leader joints)")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args(argv)

    results: dict[str, object] = {
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "python": platform.python_version(),
        "date": time.strftime("%Y-%m-%d"),
    }
    for name in args.robot:
        robot = load_robot(name)
        ik = PoseIK(robot, dt=1.0 / RATE)
        run_stream(ik, smooth_actions(robot, 4.0, seed=99))  # warm-up (imports, caches)
        entry: dict[str, object] = {"synthetic": summarize(run_stream(ik, smooth_actions(robot, args.seconds)))}
        if args.recording is not None and name == "aloha":
            merged: dict[str, list[float]] = {"ms": [], "cpu_ms": [], "pos_mm": [], "rot_deg": [], "iterations": []}
            for episode in recorded_actions(args.recording):
                for key, values in run_stream(ik, episode).items():
                    merged[key] += values
            entry["recording"] = summarize(merged)
        entry["unreachable"] = run_unreachable(ik, robot)
        results[name] = entry
        print(f"== {name} ({robot.action_dim}-D action, {len(robot.end_effectors)} end effector(s))")
        for key, value in entry.items():
            print(
                f"  {key:12s} "
                + ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in value.items())
            )  # type: ignore[union-attr]
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
