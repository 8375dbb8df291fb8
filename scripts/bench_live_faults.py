"""Freeze the planner process (SIGSTOP) at random moments during a live episode and measure what the servo sent.

A fast bimanual operator (1.3 Hz, 0.35 rad on every arm joint, grippers snapping between 0 and 1) drives the
ALOHA sim on the wall clock; a thread stops the planner for 10-200 ms every 50-300 ms. Printed per method:
stalls, servo underruns and how many of them were sent from the published plan, output-guard actions, limit
violations of the commands sent (position/velocity/acceleration/jerk, as finite differences at the servo rate),
the largest per-tick velocity and acceleration as a fraction of the limits, and the gripper range.

    uv run python scripts/bench_live_faults.py --seconds 20 --methods uttg-smooth uttg-fast uttg-precise
"""

from __future__ import annotations

import argparse
import os
import platform
import signal
import threading
import time

import numpy as np

from uttg_collect import metrics
from uttg_collect.kinematics import load_robot
from uttg_collect.pipeline.clocks import WallClock
from uttg_collect.pipeline.episode import EpisodeSpec
from uttg_collect.pipeline.live_loop import run_episode_live
from uttg_collect.pipeline.rig import Rig, RigConfig
from uttg_collect.sources.base import EpisodeContext, Sample, Source

ROBOT = load_robot("aloha")


class FastOperator(Source):
    name, kind = "fast-operator", "joints"

    def __init__(self, rate_hz: float = 25.0) -> None:
        super().__init__()
        self.rate, self._k = rate_hz, 0

    @property
    def nominal_rate(self) -> float:
        return self.rate

    def target(self, t: float) -> np.ndarray:
        q = ROBOT.home_action.copy()
        arm = np.asarray(ROBOT.arm_indices)
        q[arm] += 0.35 * np.sin(2 * np.pi * 1.3 * t + np.linspace(0.0, 2.0, len(arm)))
        limits = ROBOT.action_limits()
        q = np.clip(q, limits.lower, limits.upper)
        q[list(ROBOT.gripper_indices)] = 1.0 if int(t) % 2 == 0 else 0.0
        return q

    def start_episode(self, episode: EpisodeContext) -> None:
        self._k = 0

    def poll(self, now: float) -> list[Sample]:
        out = []
        while self._k / self.rate <= now:
            t = self._k / self.rate
            self._k += 1
            out.append(Sample(t=t, t_arrival=t, q=self.target(t), seq=self._k))
        return out

    def finished(self) -> bool:
        return False


def freeze_randomly(pid: int, seed: int, stop: threading.Event, pauses: list[float]) -> None:
    rng = np.random.default_rng(seed)
    while not stop.wait(rng.uniform(0.05, 0.3)):
        pause = float(rng.uniform(0.01, 0.2))
        os.kill(pid, signal.SIGSTOP)
        try:
            stop.wait(pause)
        finally:
            os.kill(pid, signal.SIGCONT)
        pauses.append(pause)


def run(method: str, seconds: float, seed: int, faults: bool = True) -> dict:
    clock = WallClock()
    rig = Rig(RigConfig(robot="aloha", method=method, cameras=(), watchdog_s=1.0), FastOperator())
    rig.open_source(clock.now)
    stop, pauses = threading.Event(), []
    try:
        freezer = threading.Thread(target=freeze_randomly, args=(rig.planner_process().pid, seed, stop, pauses),
                                   daemon=True)
        if faults:
            freezer.start()
        try:
            result = run_episode_live(rig, EpisodeSpec(0, seed, seconds), None, clock=clock)
        finally:
            stop.set()
            if faults:
                freezer.join()
    finally:
        rig.close()
    _, q = result.log.commands()
    dt = 1.0 / rig.config.output_rate
    arm, grippers = list(ROBOT.arm_indices), list(ROBOT.gripper_indices)
    limits = rig.limits.subset(arm)
    v = np.abs(np.diff(q[:, arm], axis=0)) / dt / limits.velocity
    a = np.abs(np.diff(q[:, arm], n=2, axis=0)) / dt**2 / limits.acceleration
    return {"method": method, "stalls": len(pauses), "frozen_s": sum(pauses), "ticks": len(q),
            **{k: result.counters.get(k, 0) for k in ("command_underruns", "underrun_plan_ticks", "guard_acted")},
            "violations": metrics.limit_violations(q[:, arm], dt, limits), "nonfinite": metrics.nonfinite(q),
            "v_max_ratio": float(v.max()), "a_max_ratio": float(a.max()),
            "gripper_range": (float(q[:, grippers].min()), float(q[:, grippers].max()))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--methods", nargs="+", default=["uttg-smooth", "uttg-fast", "uttg-precise"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-faults", action="store_true", help="the same episode without freezing (control)")
    args = parser.parse_args()
    print(f"{platform.node()} {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, {time.strftime('%Y-%m-%d')}")
    print(f"{'method':14s} {'stalls':>6s} {'frozen':>7s} {'ticks':>6s} {'underrun':>8s} {'from plan':>9s} "
          f"{'guard':>5s} {'viol':>5s} {'v/vmax':>7s} {'a/amax':>7s} gripper")
    for i, method in enumerate(args.methods):
        r = run(method, args.seconds, args.seed + i, faults=not args.no_faults)
        print(f"{r['method']:14s} {r['stalls']:6d} {r['frozen_s']:6.1f}s {r['ticks']:6d} {r['command_underruns']:8d} "
              f"{r['underrun_plan_ticks']:9d} {r['guard_acted']:5d} {r['violations']:5d} {r['v_max_ratio']:7.3f} "
              f"{r['a_max_ratio']:7.3f} [{r['gripper_range'][0]:.3f}, {r['gripper_range'][1]:.3f}]")


if __name__ == "__main__":
    main()
