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

from uttg_collect import metrics
from uttg_collect.evaluation.live_faults import FastOperator, run_with_faults
from uttg_collect.kinematics import load_robot
from uttg_collect.pipeline.clocks import WallClock
from uttg_collect.pipeline.episode import EpisodeSpec
from uttg_collect.pipeline.episode_loop import run_episode
from uttg_collect.pipeline.rig import Rig, RigConfig

ROBOT = load_robot("aloha")


@pytest.mark.parametrize("method,seed", [("uttg-smooth", 0), ("uttg-fast", 1), ("uttg-precise", 2)])
def test_frozen_planner_never_makes_the_servo_step(method: str, seed: int) -> None:
    result, rig, stalls = run_with_faults(method, 3.0, seed)
    _, q = result.log.commands()
    dt = 1.0 / rig.config.generator.rate_out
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
    rig = Rig(RigConfig(robot="aloha", cameras=()), FastOperator(ROBOT))
    rig.open_source(clock.now)
    try:
        planner = rig.planner_process()
        frozen = threading.Event()

        def freeze_once(frame: int, t: float, success: bool) -> None:
            """0.4 s into the episode (its own time, whatever the set-up took), stop the planner for 150 ms."""
            if t >= 0.4 and not frozen.is_set():
                frozen.set()
                os.kill(planner.pid, signal.SIGSTOP)
                threading.Timer(0.15, os.kill, args=(planner.pid, signal.SIGCONT)).start()

        result = run_episode(rig, EpisodeSpec(0, 0, 1.2), None, progress=freeze_once, clock=clock)
        assert frozen.is_set()
        meta = episode_meta(rig, result, "task", {})
    finally:
        rig.close()
    servo = meta["servo"]
    assert servo["command_underruns"] >= 20  # 150 ms at 200 Hz, less what the lookahead covered
    assert servo["underrun_plan_ticks"] == servo["command_underruns"]
    assert meta["metrics"]["limit_violations"] == 0
