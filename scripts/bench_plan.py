"""Planning time of one UTTG re-plan: 14 joints x 50 buffered knots, time scaling included (spec H16).

Side by side in one run: the library's compiled ``build_plan``, the numpy planner it replaced
(``tests/trajectory/numpy_planner``), the first straightforward planner (``tests/trajectory/plan_reference.py``)
and one Ruckig calculation for the same joints (the peer baseline). They are interleaved plan by plan so that
a load change on a shared machine hits all of them alike. Reports CPU time of the calling thread (robust to
other processes) and wall time, the largest difference between the compiled and the numpy planner's
outputs, and the load average. The kernels are compiled (or loaded from numba's cache) before timing.

    uv run python scripts/bench_plan.py --input ../shared/data/aloha_transfer_cube_human_dev.npz
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import ruckig

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the reference planner lives with the tests

from tests.trajectory.numpy_planner.plan_builder import build_plan as numpy_build_plan  # noqa: E402
from tests.trajectory.plan_reference import reference_build_plan  # noqa: E402
from uttg_collect.evaluation.recording import load_joint_stream  # noqa: E402
from uttg_collect.kinematics.robot_config import load_robot  # noqa: E402
from uttg_collect.trajectory.limits import JointLimits  # noqa: E402
from uttg_collect.trajectory.plan_builder import PlanRequest, build_plan  # noqa: E402

DEFAULT_INPUT = ROOT.parent / "shared" / "data" / "aloha_transfer_cube_human_dev.npz"


def make_requests(
    path: Path, limits: JointLimits, knots: int, plans: int, rate_in: float, seed: int = 0
) -> list[PlanRequest]:
    """Re-plans of the precise mode on recorded operator motion: start state + ``knots`` buffered targets."""
    episodes = load_joint_stream(path)
    rng = np.random.default_rng(seed)
    period = 1.0 / rate_in
    stride = int(round(50 / rate_in))
    requests = []
    for _ in range(plans):
        ep = episodes[rng.integers(len(episodes))]
        q = ep.values[::stride]
        start = rng.integers(0, len(q) - knots - 1)
        q0 = limits.clip_position(q[start])[0]
        targets = np.array([limits.clip_position(x)[0] for x in q[start + 1 : start + 1 + knots]])
        v0 = (q[start + 1] - q[start - 1]) / (2 * period) if start > 0 else np.zeros(q.shape[1])
        v0 = np.clip(v0, -0.5 * limits.velocity, 0.5 * limits.velocity)
        times = period * np.arange(1, knots + 1)
        requests.append(PlanRequest(0.0, q0, v0, np.zeros(q.shape[1]), times, targets, np.ones(knots)))
    return requests


def relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """Max |a - b| relative to the size of ``b`` (shapes must agree)."""
    if a.shape != b.shape:
        return float("inf")
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def percentiles(ms: np.ndarray) -> str:
    p50, p95, p99 = np.percentile(ms, [50, 95, 99])
    return f"mean {ms.mean():.3f}, p50 {p50:.3f}, p95 {p95:.3f}, p99 {p99:.3f}, max {ms.max():.3f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--input", type=Path, default=DEFAULT_INPUT)
    parser.add_argument("--knots", type=int, default=50)
    parser.add_argument("--plans", type=int, default=500)
    parser.add_argument("--rate-in", type=float, default=25.0)
    parser.add_argument("--mu", type=float, default=0.999)
    parser.add_argument("--repeats", type=int, default=1, help="time each plan this often and keep the fastest")
    args = parser.parse_args()
    limits = load_robot("aloha").action_limits()
    period = 1.0 / args.rate_in
    requests = make_requests(args.input, limits, args.knots, args.plans, args.rate_in)
    num_joints = requests[0].q.shape[0]

    otg, inp, traj = ruckig.Ruckig(num_joints), ruckig.InputParameter(num_joints), ruckig.Trajectory(num_joints)
    inp.max_velocity, inp.max_acceleration = limits.velocity.tolist(), limits.acceleration.tolist()
    inp.max_jerk = limits.jerk.tolist()

    def ruckig_plan(r: PlanRequest) -> None:
        inp.current_position, inp.current_velocity = r.q.tolist(), r.qd.tolist()
        inp.current_acceleration = [0.0] * num_joints
        inp.target_position = r.targets[-1].tolist()
        otg.calculate(inp, traj)

    methods: dict[str, Callable[[PlanRequest], object]] = {
        "uttg build_plan (compiled)": lambda r: build_plan(r, limits, args.mu, period),
        "numpy planner": lambda r: numpy_build_plan(r, limits, args.mu, period),
        "first reference planner": lambda r: reference_build_plan(r, limits, args.mu, period),
        "ruckig calculate (one target)": ruckig_plan,
    }
    build_plan(requests[0], limits, args.mu, period)  # compile, or load the kernels from numba's cache
    cpu = {name: np.empty(len(requests)) for name in methods}
    wall = {name: np.empty(len(requests)) for name in methods}
    diff_s = diff_m = diff_t = 0.0
    flags_differ = 0
    load_before = os.getloadavg()
    for i, req in enumerate(requests):
        for name, fn in methods.items():
            best_cpu = best_wall = np.inf
            for _ in range(args.repeats):
                c0, w0 = time.thread_time(), time.perf_counter()
                out = fn(req)
                best_cpu = min(best_cpu, time.thread_time() - c0)
                best_wall = min(best_wall, time.perf_counter() - w0)
            cpu[name][i], wall[name][i] = 1000 * best_cpu, 1000 * best_wall
            if name == "uttg build_plan (compiled)":
                plan = out
            elif name == "numpy planner":
                traj_new, traj_old = plan.trajectory, out.trajectory
                diff_s = max(diff_s, relative_difference(traj_new.values, traj_old.values))
                diff_m = max(diff_m, relative_difference(traj_new.accelerations, traj_old.accelerations))
                diff_t = max(
                    diff_t,
                    relative_difference(traj_new.times, traj_old.times),
                    relative_difference(plan.knot_times, out.knot_times),
                )
                flags_differ += (plan.feasible != out.feasible) + (plan.in_range != out.in_range)
    load_after = os.getloadavg()

    print(
        f"{args.plans} plans, {args.knots} knots x {num_joints} joints, mu {args.mu}, time scaling included; "
        f"CPU ms (fastest of {args.repeats}); load average {load_before[0]:.2f} -> {load_after[0]:.2f} "
        f"on {os.cpu_count()} CPUs"
    )
    for name in methods:
        print(f"  {name:30s} {percentiles(cpu[name])}; wall p99 {np.percentile(wall[name], 99):.3f}")
    new, old = cpu["uttg build_plan (compiled)"], cpu["numpy planner"]
    print(
        f"  speed-up numpy/compiled: p50 {np.median(old) / np.median(new):.2f}x, "
        f"p99 {np.percentile(old, 99) / np.percentile(new, 99):.2f}x; "
        f"compiled/ruckig p99 {np.percentile(new, 99) / np.percentile(cpu['ruckig calculate (one target)'], 99):.1f}"
    )
    print(
        f"  compiled vs numpy: max relative difference values {diff_s:.1e}, accelerations {diff_m:.1e}, "
        f"times {diff_t:.1e}; feasible/in_range flags differing: {flags_differ}"
    )


if __name__ == "__main__":
    main()
