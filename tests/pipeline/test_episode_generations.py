"""A new episode never reads what the planner process still wrote for the previous one.

The parent starts an episode by clearing the ring and the plan board and sending "start"; until the child has
read that message it may still write ticks (and publish plans) of the previous episode. On the same time base
those carry the same tick numbers as the new episode's, so every entry is tagged with its episode generation and
readers take only the current one.
"""

from __future__ import annotations

import time

import numpy as np

from tests.pipeline.test_planner import LIMITS, _planner
from uttg_collect.pipeline.plan_board import PlanBoard, board_size
from uttg_collect.pipeline.planner import PlannerSpec
from uttg_collect.pipeline.planner_process import SLOTS, PlannerProcess


def _moving_plan():
    planner = _planner()
    planner.start(0.0, np.zeros(2))
    planner.push(1, 0.04, np.array([0.5, -0.5]), now=0.04)
    planner.tick(8, 0.04)
    assert planner.follower is not None
    plan = planner.follower.plan()
    assert plan is not None
    return plan


def _current_ticks(process: PlannerProcess, epoch: float, timeout_s: float = 5.0) -> list:
    """The states of the ticks around now, once the child has computed some."""
    deadline = time.perf_counter() + timeout_s
    while time.perf_counter() < deadline:
        now = int((time.perf_counter() - epoch) * 200.0)
        states = [state for j in range(now - 2, now + 6) if (state := process.tick(j)) is not None]
        if states:
            return states
        time.sleep(0.002)
    return []


def test_the_board_ignores_a_plan_published_for_another_generation():
    board = PlanBoard(bytearray(board_size()))
    plan = _moving_plan()
    board.clear(generation=2)
    board.publish(plan, 0.04, generation=1)  # the previous episode's planner, late
    assert board.plan_at(0.1, first_underrun_tick=True) is None
    board.publish(plan, 0.04, generation=2)
    assert board.plan_at(0.1, first_underrun_tick=True) is not None


def test_ticks_written_for_the_previous_episode_are_not_read_as_the_new_ones():
    process = PlannerProcess(PlannerSpec("uttg-smooth", LIMITS, None, 25.0, 200.0))
    try:
        epoch = time.perf_counter()
        process.start(0.0, np.zeros(2), epoch=epoch)
        process.wait_first_ticks()
        process.push(1, 0.0, np.array([0.5, -0.5]))
        assert _current_ticks(process, epoch)

        # the new episode on the same time base, then a late write of the old one at a tick far enough ahead
        # that the child does not reach it during the check
        process.start(0.0, np.full(2, 0.25), epoch=epoch)
        k = int((time.perf_counter() - epoch) * 200.0) + 400
        stale = process._ring[k % SLOTS]
        stale[1:] = process._generation - 1
        stale[0] = k
        assert process.tick(k) is None

        fresh = _current_ticks(process, epoch)
        assert fresh and all(np.allclose(q, 0.25) for q, _, _ in fresh)  # it rests where it started
    finally:
        process.close()
