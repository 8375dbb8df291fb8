"""Wiring of one connected ``uttg`` teleoperator: robot model, action keys, source, IK, generator, clock.

Everything that can be checked before the first ``get_action()`` is checked here, so a bad flag fails at
``connect()`` with a message naming it: the generator spec, the source type, a scripted source without a sim
robot, an inner teleoperator whose joints are not the robot's.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from uttg_collect.lerobot_plugin.action_keys import check_inner_keys, robot_action_keys
from uttg_collect.lerobot_plugin.config_uttg import UttgConfig
from uttg_collect.lerobot_plugin.errors import PluginConfigError
from uttg_collect.lerobot_plugin.registry import SimLink, SimRobotRegistry
from uttg_collect.lerobot_plugin.scene_views import LinkedSceneView, RestingSceneView
from uttg_collect.lerobot_plugin.teleop_clock import SimTeleopClock, WallTeleopClock
from uttg_collect.lerobot_plugin.units import leader_entries, unit_scales
from uttg_collect.pipeline.sim_driver import SimClockDriver
from uttg_collect.pipeline.wall_driver import WallClockDriver
from uttg_collect.sources.base import Source, SourceContext
from uttg_collect.sources.configs import LeaderSourceConfig, SourceConfig

logger = logging.getLogger(__name__)

#: wall clock: a servo this many ticks late skips ahead (the robot only takes the newest command)
MAX_LAG_TICKS = 5


def resolve_model(config: UttgConfig, link: SimLink | None) -> str:
    """The kinematic model: ``--teleop.robot_model`` or the linked sim robot's (they must agree)."""
    if link is not None:
        if config.robot_model and config.robot_model != link.robot_model:
            raise PluginConfigError(
                f"--teleop.robot_model={config.robot_model} but the linked sim robot is {link.robot_model!r}; "
                "drop --teleop.robot_model or link another robot with --teleop.sim_robot_id"
            )
        return link.robot_model
    if not config.robot_model:
        raise PluginConfigError(
            "the uttg teleoperator needs the robot's joint limits: with a robot that is not a uttg sim robot, give "
            "--teleop.robot_model (aloha, franka, or a robot parameter file made by `uttg-config generate`)"
        )
    return config.robot_model


def method_spec(config: UttgConfig) -> str:
    return config.generator.method_spec()


def choose_clock(config: UttgConfig, link: SimLink | None, source: Source) -> str:
    from uttg_collect.settings import choose_clock as choose

    return choose(
        config.clock,
        source.live,
        link is not None,
        flag="--teleop.clock",
        source_flag="--teleop.source.type",
        source_name=source.name,
    )


@dataclass
class TeleopSession:
    """A connected teleoperator's parts; ``command()`` is the current joint command ``(A,)``."""

    keys: tuple[str, ...]
    source: Source
    clock: SimTeleopClock | WallTeleopClock
    link: SimLink | None
    method: str
    #: robot units per SI unit (``--teleop.units``)
    scales: np.ndarray

    def command(self) -> np.ndarray:
        return self.clock.command() * self.scales

    def close(self) -> None:
        try:
            self.clock.close()
        finally:
            if self.link is not None:
                self.link.set_scene_provider(None)
            self.source.close()
            logger.info("uttg teleoperator closed: %s", self.clock.summary())


def open_session(config: UttgConfig, registry: SimRobotRegistry) -> TeleopSession:
    """Build, check and start everything (see module docstring)."""
    from uttg_collect.kinematics import load_robot
    from uttg_collect.methods import UnknownMethodError, make_follower
    from uttg_collect.pipeline.rig import planning_limits
    from uttg_collect.pipeline.source_factory import build_source

    if not isinstance(config.source, SourceConfig):
        raise PluginConfigError(
            f"--teleop.source.type must be one of {sorted(SourceConfig.get_known_choices())}, "
            f"got {type(config.source).__name__}"
        )
    link = registry.find(config.sim_robot_id)
    if config.source.type == "scripted":
        link = registry.require(config.sim_robot_id, "--teleop.source.type=scripted (it watches the simulated scene)")
    model = resolve_model(config, link)
    robot = load_robot(model)
    keys = robot_action_keys(robot.action_names, link, config.action_suffix)
    scales = unit_scales(robot.action_dim, robot.gripper_indices, config.units)
    if link is not None and config.units != "si":
        raise PluginConfigError(f"uttg sim robots take SI units: drop --teleop.units={config.units}")
    method, rate_out = method_spec(config), config.generator.rate_out
    source_config, inner = config.source, None
    if isinstance(source_config, LeaderSourceConfig):
        source_config, inner = _prepare_leader(source_config, robot.action_names, keys, scales)
    source = build_source(source_config, model)
    if inner is not None:
        source.teleop = inner  # created (not connected) for the key check; the source connects it
    clock = choose_clock(config, link, source)
    limits = planning_limits(robot.action_limits(), robot.gripper_indices, 1.0)
    try:
        make_follower(method, limits, source.nominal_rate, rate_out, groups=robot.actuator_groups)
    except (UnknownMethodError, ValueError) as err:
        raise PluginConfigError(f"--teleop.generator.method/--teleop.generator.mode: {err}") from err

    home = np.asarray(link.home_action if link is not None else robot.home_action, dtype=float)
    fk = _lazy_fk(robot)
    view = LinkedSceneView(link, fk) if link is not None else RestingSceneView(home, fk)
    driver = _driver(clock, method, rate_out, robot, model, source, limits, config)
    teleop_clock: SimTeleopClock | WallTeleopClock
    if isinstance(driver, SimClockDriver):
        assert link is not None
        teleop_clock = SimTeleopClock(driver, link, view)
    else:
        teleop_clock = WallTeleopClock(driver, view, link, home, config.first_input_timeout_s)

    context = SourceContext(
        action_names=tuple(robot.action_names),
        home_action=home,
        num_end_effectors=len(robot.end_effectors),
        gripper_indices=tuple(robot.gripper_indices),
        now=teleop_clock.now,
        env_name=link.env_name if link else "",
    )
    if isinstance(driver, WallClockDriver):
        driver.clock.start()  # sources stamp on this clock from open() on
    try:
        source.open(context)
        if link is not None:
            link.set_scene_provider(source.initial_scene)
        teleop_clock.start()
    except BaseException:
        source.close()  # a leader that connected must not stay connected
        if link is not None:
            link.set_scene_provider(None)
        if isinstance(driver, WallClockDriver):
            driver.stop()
            driver.planner.close()
        raise
    logger.info(
        "uttg teleoperator: %s source (%g Hz) -> %s at %g Hz on the %s clock, robot model %s%s",
        source.name,
        source.nominal_rate,
        method,
        rate_out,
        clock,
        model,
        f", linked to sim robot {link.env_name}" if link is not None else "",
    )
    return TeleopSession(keys=keys, source=source, clock=teleop_clock, link=link, method=method, scales=scales)


def _driver(
    clock: str, method: str, rate_out: float, robot: Any, model: str, source: Source, limits: Any, config: UttgConfig
) -> SimClockDriver | WallClockDriver:
    """The command pipeline of this teleoperator on its clock (the planner in a child process on the wall)."""
    from uttg_collect.pipeline.clocks import SimClock, WallClock
    from uttg_collect.pipeline.drivers import make_driver
    from uttg_collect.pipeline.input_stage import InputStage
    from uttg_collect.pipeline.planner import Planner, PlannerSpec
    from uttg_collect.pipeline.planner_process import PlannerProcess

    spec = PlannerSpec(
        method,
        limits,
        robot.actuator_groups,
        source.nominal_rate,
        rate_out,
        ik_robot=model if source.kind == "poses" else None,
        ik_posture_weight=config.ik.posture_weight,
    )
    stage = InputStage(robot.action_dim, source.foreign_clock)
    wall = clock == "wall"
    if not wall:
        # the planner runs inside LeRobot's loop here: its kernels load now, not in the first get_action()
        # (measured 345 ms, ten frames of a 30 fps recording)
        from uttg_collect.trajectory.compiled.warmup import load_kernels

        load_kernels()
    return make_driver(
        WallClock() if wall else SimClock(),
        source,
        stage,
        PlannerProcess(spec, config.generator.lookahead_s) if wall else Planner(spec),
        limits,
        robot.action_limits(),
        rate_out,
        config.generator.watchdog_s,
        max_lag_ticks=MAX_LAG_TICKS,
        realtime=config.generator.realtime,
    )


def _prepare_leader(
    config: LeaderSourceConfig, names: tuple[str, ...], keys: tuple[str, ...], scales: np.ndarray
) -> tuple[LeaderSourceConfig, Any]:
    """Create the inner LeRobot teleoperator (not connected), refuse joints that are not the robot's, and map
    its readings to SI units; returns the source config to build and the teleoperator (or None)."""
    if config.mapping != "joints" or config.joint_map or config.teleop is None:
        return config, None  # an explicit joint map or FK mapping: the source checks its own entries
    from lerobot.teleoperators import make_teleoperator_from_config

    from uttg_collect.sources.base import SourceStartError

    try:
        inner = make_teleoperator_from_config(config.teleop)
    except Exception as err:  # LeRobot raises ValueError/ImportError/device errors
        raise SourceStartError(f"leader: cannot create teleoperator {config.teleop.type}: {err}") from err
    try:
        inner_keys = list(inner.action_features)
    except Exception:  # some devices only know their features once connected
        logger.debug("inner teleoperator features unavailable before connect", exc_info=True)
        return config, inner
    check_inner_keys(config.teleop.type, inner_keys, names, keys)
    if np.any(scales != 1.0):
        config = replace(config, joint_map=leader_entries(names, inner_keys, scales))
    return config, inner


def _lazy_fk(robot: Any) -> Callable[[np.ndarray], np.ndarray]:
    """FK (pinocchio) built on first use: joint sources never need it."""
    holder: dict[str, Any] = {}

    def fk(action: np.ndarray) -> np.ndarray:
        if "fk" not in holder:
            from uttg_collect.kinematics.fk import ForwardKinematics

            holder["fk"] = ForwardKinematics(robot)
        return holder["fk"].from_action(action)

    return fk
