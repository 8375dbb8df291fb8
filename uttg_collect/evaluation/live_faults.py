"""Fault injection on the wall clock: a fast operator, and a planner process frozen at random moments.

What ``scripts/bench_live_faults.py`` measures and ``tests/pipeline/test_live_faults.py`` checks: while a
bimanual operator moves faster than the limits allow, the planner process is stopped (SIGSTOP) for 10-200 ms
every 50-300 ms; every command the servo sends must still be finite and within the limits.
"""

from __future__ import annotations

import os
import signal
import threading

import numpy as np

from uttg_collect.kinematics import load_robot
from uttg_collect.kinematics.robot_config import RobotConfig
from uttg_collect.pipeline.clocks import WallClock
from uttg_collect.pipeline.episode import EpisodeResult, EpisodeSpec
from uttg_collect.pipeline.episode_loop import run_episode
from uttg_collect.pipeline.rig import Rig, RigConfig
from uttg_collect.settings import GeneratorSettings
from uttg_collect.sources.base import EpisodeContext, Sample, Source


class FastOperator(Source):
    """Every arm joint swings 0.35 rad at 1.3 Hz (beyond the velocity limit at the peaks); the grippers snap
    between 0 and 1 every second."""

    name, kind = "fast-operator", "joints"

    def __init__(self, robot: RobotConfig, rate_hz: float = 25.0) -> None:
        super().__init__()
        self.robot, self.rate, self._k = robot, rate_hz, 0

    @property
    def nominal_rate(self) -> float:
        return self.rate

    def target(self, t: float) -> np.ndarray:
        robot, limits = self.robot, self.robot.action_limits()
        q = robot.home_action.copy()
        arm = np.asarray(robot.arm_indices)
        q[arm] += 0.35 * np.sin(2 * np.pi * 1.3 * t + np.linspace(0.0, 2.0, len(arm)))
        q = np.clip(q, limits.lower, limits.upper)
        q[list(robot.gripper_indices)] = 1.0 if int(t) % 2 == 0 else 0.0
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
    """Stop process ``pid`` for 10-200 ms every 50-300 ms until ``stop``; each pause is appended."""
    rng = np.random.default_rng(seed)
    while not stop.wait(rng.uniform(0.05, 0.3)):
        pause = float(rng.uniform(0.01, 0.2))
        os.kill(pid, signal.SIGSTOP)
        try:
            stop.wait(pause)
        finally:
            os.kill(pid, signal.SIGCONT)
        pauses.append(pause)


def run_with_faults(
    method: str, seconds: float, seed: int, faults: bool = True, robot: str = "aloha"
) -> tuple[EpisodeResult, Rig, list[float]]:
    """One live episode of :class:`FastOperator` with the planner frozen at random (``faults``); returns the
    result, the (closed) rig and the pauses."""
    clock = WallClock()
    rig = Rig(
        RigConfig(robot=robot, generator=GeneratorSettings(method=method, watchdog_s=1.0), cameras=()),
        FastOperator(load_robot(robot)),
    )
    rig.open_source(clock.now)
    stop = threading.Event()
    pauses: list[float] = []
    try:
        freezer = threading.Thread(
            target=freeze_randomly, args=(rig.planner_process().pid, seed, stop, pauses), daemon=True
        )
        if faults:
            freezer.start()
        try:
            result = run_episode(rig, EpisodeSpec(0, seed, seconds), None, clock=clock)
        finally:
            stop.set()
            if faults:
                freezer.join()
    finally:
        rig.close()
    return result, rig, pauses
