"""Fault injection on the wall clock: the planner process is frozen (SIGSTOP) at random moments while an
operator moves fast; every command the servo sends must stay finite and within the limits.

Before the servo could evaluate the published plan, an underrun held the last command and then jumped to the
current plan: one tick moved a joint by 9x its velocity limit.
"""

from __future__ import annotations

import os
import signal
import threading

import numpy as np
import pytest

from tests.pipeline.helpers import WaveSource
from uttg_collect import metrics
from uttg_collect.kinematics import load_robot
from uttg_collect.pipeline.clocks import WallClock
from uttg_collect.pipeline.episode import EpisodeSpec
from uttg_collect.pipeline.live_loop import run_episode_live
from uttg_collect.pipeline.rig import Rig, RigConfig

ROBOT = load_robot("aloha")
HOME = ROBOT.home_action


class FastOperator(WaveSource):
    """Both arms swing at 1.3 Hz, 0.35 rad: faster than the velocity limit allows at the peaks."""

    def target(self, t: float) -> np.ndarray:
        q = self.home.copy()
        arm = np.asarray(ROBOT.arm_indices)
        phase = np.linspace(0.0, 2.0, len(arm))
        q[arm] += 0.35 * np.sin(2 * np.pi * 1.3 * t + phase)
        q = np.clip(q, ROBOT.action_limits().lower, ROBOT.action_limits().upper)
        for g in ROBOT.gripper_indices:  # open/close every second, to the ends of the range
            q[g] = 1.0 if int(t) % 2 == 0 else 0.0
        return q


def _freezer(pid: int, seed: int, stop: threading.Event, stalls: list[float]) -> None:
    rng = np.random.default_rng(seed)
    while not stop.wait(rng.uniform(0.05, 0.3)):
        pause = float(rng.uniform(0.01, 0.2))
        os.kill(pid, signal.SIGSTOP)
        try:
            stop.wait(pause)
        finally:
            os.kill(pid, signal.SIGCONT)
        stalls.append(pause)


@pytest.mark.parametrize("method,seed", [("uttg-smooth", 0), ("uttg-fast", 1), ("uttg-precise", 2)])
def test_frozen_planner_never_makes_the_servo_step(method: str, seed: int) -> None:
    clock = WallClock()
    rig = Rig(RigConfig(robot="aloha", method=method, cameras=(), watchdog_s=1.0), FastOperator(HOME, duration_s=10))
    rig.open_source(clock.now)
    stop, stalls = threading.Event(), []
    try:
        planner = rig.planner_process()
        freezer = threading.Thread(target=_freezer, args=(planner.pid, seed, stop, stalls), daemon=True)
        freezer.start()
        try:
            result = run_episode_live(rig, EpisodeSpec(0, 0, 3.0), None, clock=clock)
        finally:
            stop.set()
            freezer.join()
    finally:
        rig.close()
    t, q = result.log.commands()
    dt = 1.0 / rig.config.output_rate
    arm, grippers = list(ROBOT.arm_indices), list(ROBOT.gripper_indices)
    assert len(stalls) >= 5
    assert result.counters["command_underruns"] > 0  # the faults really starved the servo
    assert result.counters["underrun_plan_ticks"] == result.counters["command_underruns"]  # none held
    # the servo and the planner agree on which plan runs: the guard (last line of defence) barely ever acts
    assert result.counters["guard_acted"] <= 0.01 * len(q)
    assert np.all(np.isfinite(q))
    assert metrics.limit_violations(q[:, arm], dt, rig.limits.subset(arm)) == 0
    assert q[:, grippers].min() >= 0.0 and q[:, grippers].max() <= 1.0
    assert np.ptp(q[:, arm[0]]) > 0.2  # and the robot did follow the operator


def test_underruns_are_stored_with_the_episode() -> None:
    from uttg_collect.pipeline.episode_meta import episode_meta

    clock = WallClock()
    rig = Rig(RigConfig(robot="aloha", cameras=()), FastOperator(HOME, duration_s=10))
    rig.open_source(clock.now)
    try:
        planner = rig.planner_process()
        timer = threading.Timer(0.5, lambda: (os.kill(planner.pid, signal.SIGSTOP), threading.Timer(
            0.15, os.kill, args=(planner.pid, signal.SIGCONT)).start()))
        timer.start()
        result = run_episode_live(rig, EpisodeSpec(0, 0, 1.2), None, clock=clock)
        meta = episode_meta(rig, result, "task", {})
    finally:
        rig.close()
    servo = meta["servo"]
    assert servo["command_underruns"] >= 20  # 150 ms at 200 Hz, less what the lookahead covered
    assert servo["underrun_plan_ticks"] == servo["command_underruns"]
    assert meta["metrics"]["limit_violations"] == 0
