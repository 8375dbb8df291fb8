"""Planning time of one UTTG re-plan: 14 joints x 50 buffered knots, time scaling included (spec H16).

Side by side in one run with one Ruckig calculation for the same joints (the peer baseline). Reports CPU
time of the calling thread (robust to other processes on a shared machine) and wall time.

    uv run python scripts/bench_plan.py --input ../shared/data/aloha_transfer_cube_human_dev.npz
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import ruckig

from uttg_collect.evaluation.recording import load_joint_stream
from uttg_collect.kinematics.robot_config import load_robot
from uttg_collect.trajectory.plan_builder import PlanRequest, build_plan


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--input", required=True, type=Path)
    parser.add_argument("--knots", type=int, default=50)
    parser.add_argument("--plans", type=int, default=500)
    parser.add_argument("--rate-in", type=float, default=25.0)
    args = parser.parse_args()
    robot = load_robot("aloha")
    limits = robot.action_limits()
    episodes = load_joint_stream(args.input)
    rng = np.random.default_rng(0)
    period = 1.0 / args.rate_in
    stride = int(round(50 / args.rate_in))
    requests = []
    for _ in range(args.plans):
        ep = episodes[rng.integers(len(episodes))]
        q = ep.values[::stride]
        start = rng.integers(0, len(q) - args.knots - 1)
        q0 = limits.clip_position(q[start])[0]
        targets = np.array([limits.clip_position(x)[0] for x in q[start + 1 : start + 1 + args.knots]])
        v0 = (q[start + 1] - q[start - 1]) / (2 * period) if start > 0 else np.zeros(14)
        v0 = np.clip(v0, -0.5 * limits.velocity, 0.5 * limits.velocity)
        times = period * np.arange(1, args.knots + 1)
        requests.append(PlanRequest(0.0, q0, v0, np.zeros(14), times, targets, np.ones(args.knots)))

    def timed(fn) -> tuple[np.ndarray, np.ndarray]:
        cpu, wall = [], []
        for req in requests:
            c0, w0 = time.thread_time(), time.perf_counter()
            fn(req)
            cpu.append(time.thread_time() - c0)
            wall.append(time.perf_counter() - w0)
        return 1000 * np.array(cpu), 1000 * np.array(wall)

    uttg, uttg_wall = timed(lambda r: build_plan(r, limits, 0.999, period))
    otg, inp, traj = ruckig.Ruckig(14), ruckig.InputParameter(14), ruckig.Trajectory(14)
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = limits.velocity.tolist(), limits.acceleration.tolist(), limits.jerk.tolist()

    def ruckig_plan(r: PlanRequest) -> None:
        inp.current_position, inp.current_velocity = r.q.tolist(), r.qd.tolist()
        inp.current_acceleration = [0.0] * 14
        inp.target_position = r.targets[-1].tolist()
        otg.calculate(inp, traj)

    peer, peer_wall = timed(ruckig_plan)
    print(f"{args.plans} plans, {args.knots} knots x 14 joints, time scaling included (CPU ms; wall ms)")
    print(f"  uttg build_plan: mean {uttg.mean():.3f}, p50 {np.median(uttg):.3f}, p99 {np.percentile(uttg, 99):.3f}, "
          f"max {uttg.max():.3f}; wall p50 {np.median(uttg_wall):.3f}, p99 {np.percentile(uttg_wall, 99):.3f}")
    print(f"  ruckig calculate (one target): mean {peer.mean():.3f}, p99 {np.percentile(peer, 99):.3f}; "
          f"wall p99 {np.percentile(peer_wall, 99):.3f}")
    print(f"  ratio uttg/ruckig p99: {np.percentile(uttg, 99) / np.percentile(peer, 99):.1f}")


if __name__ == "__main__":
    main()
