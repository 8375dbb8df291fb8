"""The planning half of the command pipeline, in this process: what a push does, a robot whose position is
unknown, a bad sample, a re-plan that fails (the plan finishes at rest, a new follower starts there), and which
late-arriving samples the pipeline keeps."""

from __future__ import annotations

import numpy as np
import pytest

from uttg_collect.pipeline.planner import Planner, PlannerSpec
from uttg_collect.sources.base import Sample, Source
from uttg_collect.trajectory.limits import JointLimits

LIMITS = JointLimits(
    lower=np.full(2, -3.0),
    upper=np.full(2, 3.0),
    velocity=np.full(2, 2.0),
    acceleration=np.full(2, 20.0),
    jerk=np.full(2, 1000.0),
    names=("a", "b"),
)


def _planner(method: str = "uttg-smooth") -> Planner:
    return Planner(PlannerSpec(method, LIMITS, None, 25.0, 200.0))


def test_pushes_report_their_outcome_and_the_command_follows():
    planner = _planner()
    planner.start(0.0, np.zeros(2))
    for k in range(401):  # the output ticks; an input every 8th (25 Hz into 200 Hz)
        if k % 8 == 0 and 0 < k <= 200:
            planner.push(k // 8, k * 0.005, np.array([0.2, -0.1]), now=k * 0.005)
        state = planner.tick(k, k * 0.005)
    results = planner.results()
    assert [r[0] for r in results] == list(range(1, 26)) and {r[1] for r in results} == {"accepted"}
    assert planner.results() == []  # read once
    q, qd, _ = state
    assert q == pytest.approx([0.2, -0.1], abs=1e-3) and np.abs(qd).max() < 1e-2


def test_an_unknown_robot_position_starts_at_the_first_target():
    planner = _planner()
    planner.start(0.0, np.zeros(2), wait_for_target=True)
    assert planner.tick(0, 0.0) is None
    planner.push(0, 0.5, np.array([1.0, 1.0]), now=0.5)
    q, qd, _ = planner.tick(100, 0.5)
    assert q == pytest.approx([1.0, 1.0]) and qd == pytest.approx([0.0, 0.0])


def test_a_bad_sample_is_counted_and_the_stream_goes_on():
    planner = _planner()
    planner.start(0.0, np.zeros(2))
    row, status, target, _, _, reason = planner.push(3, 0.04, np.array([np.nan, 0.0]), now=0.04)
    assert (row, status, target) == (3, "invalid", None) and "InvalidTargetError" in reason
    assert planner.push(4, 0.08, np.array([0.1, 0.0]), now=0.08)[1] == "accepted"
    assert planner.summary()["sample_errors"] == 1


def test_a_failing_replan_finishes_the_plan_at_rest_and_starts_again_there():
    planner = _planner()
    planner.start(0.0, np.zeros(2))
    for i in range(1, 4):
        planner.push(i, i * 0.04, np.array([0.5, 0.0]), now=i * 0.04)
    before = planner.tick(24, 0.12)
    assert before is not None
    plan = planner.follower.plan()

    def broken(t: float):
        raise ArithmeticError("solver blew up")

    planner.follower.state = broken
    q, _, _ = planner.tick(25, 0.125)
    assert planner.summary()["plan_errors"] == 1 and planner.follower.state is not broken
    from uttg_collect.trajectory.piecewise import end_time, evaluate_state

    assert q == pytest.approx(evaluate_state(plan, 0.125, 2)[0])  # the published plan goes on
    rest = end_time(plan)
    q_rest, qd_rest, _ = planner.tick(1000, rest + 1.0)
    assert q_rest == pytest.approx(evaluate_state(plan, rest, 2)[0]) and np.abs(qd_rest).max() < 1e-9


def test_the_pipeline_checks_nothing_of_its_source_before_the_first_episode():
    """The teleoperator's servo runs before a sim robot's first scene starts the episode (and so the source's)."""
    from uttg_collect.pipeline.clocks import SimClock
    from uttg_collect.pipeline.drivers import make_driver
    from uttg_collect.pipeline.input_stage import InputStage
    from uttg_collect.sources.scripted.operator import ScriptedSource

    source = ScriptedSource()  # its state exists from start_episode on
    driver = make_driver(SimClock(), source, InputStage(2), _planner(), LIMITS, LIMITS, 200.0, 0.5)
    assert driver.pipeline.check(0.0) is False
    assert driver.pipeline.command(0, 0.0) is None


class _LateArrivals(Source):
    """Samples whose arrival is ``ahead`` past the ``now`` of the poll that returns them."""

    name, kind = "late", "joints"

    def __init__(self, aheads: list[float]) -> None:
        super().__init__()
        self.aheads = aheads

    @property
    def nominal_rate(self) -> float:
        return 25.0

    def poll(self, now: float) -> list[Sample]:
        out = [Sample(t=now + a, t_arrival=now + a, q=np.array([0.1, 0.0]), seq=i) for i, a in enumerate(self.aheads)]
        self.aheads = []
        return out


def test_a_sample_that_arrived_during_its_poll_is_kept_and_one_from_a_previous_episode_is_dropped():
    """On the wall clock a datagram can arrive while a poll waits for the GIL (a few ms after its ``now``);
    only one stamped on a previous episode's clock (seconds ahead) is stale."""
    from uttg_collect.pipeline.command_output import CommandOutput
    from uttg_collect.pipeline.command_pipeline import CommandPipeline
    from uttg_collect.pipeline.episode_log import EpisodeLog
    from uttg_collect.pipeline.input_stage import InputStage

    source = _LateArrivals([0.004, 0.02, 3.0])
    output = CommandOutput(LIMITS, LIMITS, 0.005)
    pipeline = CommandPipeline(source, InputStage(2), _planner(), output, 0.5, drop_stale=True)
    log = EpisodeLog("joints", 2)
    pipeline.start_episode(0.0, np.zeros(2), log, None)
    assert pipeline.feed(1.0) == 3
    assert pipeline.stale_inputs == 1
    assert [row.seq for row in log.inputs] == [0, 1]
