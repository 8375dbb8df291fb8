"""The command pipeline on a clock: what every entry point builds (``uttg-record``'s rig, the teleoperator)."""

from __future__ import annotations

from uttg_collect.pipeline.clocks import SimClock, WallClock
from uttg_collect.pipeline.command_output import CommandOutput
from uttg_collect.pipeline.command_pipeline import CommandPipeline
from uttg_collect.pipeline.input_stage import InputStage
from uttg_collect.pipeline.planner import Planner
from uttg_collect.pipeline.planner_process import PlannerProcess
from uttg_collect.pipeline.sim_driver import SimClockDriver
from uttg_collect.pipeline.wall_driver import WallClockDriver
from uttg_collect.sources.base import Source
from uttg_collect.trajectory.limits import JointLimits


def make_driver(
    clock: SimClock | WallClock,
    source: Source,
    stage: InputStage,
    planner: Planner | PlannerProcess,
    planning_limits: JointLimits,
    robot_limits: JointLimits,
    rate_out: float,
    watchdog_s: float,
    max_lag_ticks: int | None = None,
    realtime: bool = True,
) -> SimClockDriver | WallClockDriver:
    """A pipeline with its output guard (``planning_limits``, clipped into ``robot_limits``) and the driver of
    ``clock``; on the wall clock the planner is a :class:`PlannerProcess` and samples stamped in its future
    (a previous episode's) are dropped. ``max_lag_ticks``, ``realtime``: see :class:`WallClockDriver`."""
    output = CommandOutput(planning_limits, robot_limits, 1.0 / rate_out)
    wall = isinstance(clock, WallClock)
    pipeline = CommandPipeline(source, stage, planner, output, watchdog_s, drop_stale=wall)
    if isinstance(clock, WallClock):
        return WallClockDriver(pipeline, rate_out, clock, max_lag_ticks, realtime)
    return SimClockDriver(pipeline, rate_out, clock)
