"""Everything an episode runs on, built once per session: env, robot model, IK, source, follower factory.

The robot parameter file and the sim must describe the same action vector (names, order); the rig checks
this up front so that a mismatched ``--robot``/``--env`` pair fails with a clear message, not mid-episode.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from uttg_collect.errors import UttgError
from uttg_collect.pipeline.clocks import SimClock, WallClock
from uttg_collect.pipeline.drivers import make_driver
from uttg_collect.pipeline.planner import Planner, PlannerSpec
from uttg_collect.pipeline.planner_process import PlannerProcess
from uttg_collect.pipeline.sim_driver import SimClockDriver
from uttg_collect.pipeline.wall_driver import WallClockDriver
from uttg_collect.provenance import software
from uttg_collect.settings.generator import GeneratorSettings
from uttg_collect.settings.ik import IKSettings
from uttg_collect.sources.base import Source, SourceContext
from uttg_collect.trajectory.limits import JointLimits

logger = logging.getLogger(__name__)


class RigError(UttgError, ValueError):
    """The robot, env and source cannot work together (wrong action layout, unknown env)."""


@dataclass
class RigConfig:
    robot: str = "aloha"
    env: str | None = None  # default: the robot file's defaults.env
    #: the generator (mode/method, rate_out, watchdog_s), as the user gave it
    generator: GeneratorSettings = field(default_factory=GeneratorSettings)
    fps: float = 50.0
    cameras: Sequence[str] = ("top",)
    width: int = 640
    height: int = 480
    geom_groups: tuple[int, ...] | None = None
    tail_s: float = 0.5
    #: pose inputs: PlaCo IK (posture weight)
    ik: IKSettings = field(default_factory=IKSettings)
    #: normalized gripper range the planner may overshoot by (the sim clips into 0..1, see planning_limits)
    gripper_margin: float = 1.0
    extra: dict = field(default_factory=dict)

    @property
    def env_name(self) -> str:
        if self.env:
            return self.env
        from uttg_collect.kinematics.robot_defaults import load_robot_defaults

        env = load_robot_defaults(self.robot).env
        if env is None:
            raise RigError(f"robot {self.robot!r} has no default env (no defaults.env in its file); pass --env")
        return env


def planning_limits(limits: JointLimits, gripper_indices: Sequence[int], margin: float) -> JointLimits:
    """The follower's limits: the robot's, with each gripper's 0..1 position range widened by ``margin``.

    The generator rejects any plan whose spline overshoots a position limit. A gripper is commanded to its
    limits all the time (fully open = 1, closed = 0), and a smoothing spline toward a target on the limit
    overshoots it slightly, so every re-plan would be rejected and the command would freeze. Letting the
    plan overshoot the normalized gripper range is harmless: the sim clips the gripper command into 0..1.
    """
    lower, upper = limits.lower.copy(), limits.upper.copy()
    idx = list(gripper_indices)
    lower[idx] -= margin
    upper[idx] += margin
    return JointLimits(lower, upper, limits.velocity, limits.acceleration, limits.jerk, limits.names)


class Rig:
    """Env + robot + IK + source, opened together and closed together."""

    def __init__(self, config: RigConfig, source: Source) -> None:
        from uttg_collect.envs import make_env
        from uttg_collect.envs.rendering import RenderConfig
        from uttg_collect.kinematics import load_robot
        from uttg_collect.kinematics.fk import ForwardKinematics
        from uttg_collect.pipeline.input_stage import InputStage

        if config.generator.rate_out <= 0 or config.fps <= 0:
            raise RigError(f"output rate and fps must be > 0, got {config.generator.rate_out} and {config.fps}")
        self.config = config
        self.env_name = config.env_name
        self.robot = load_robot(config.robot)
        try:
            self.env = make_env(self.env_name)
        except ValueError as err:
            raise RigError(str(err)) from err
        if tuple(self.env.action_names) != tuple(self.robot.action_names):
            self.env.close()
            raise RigError(
                f"robot {config.robot!r} has actions {list(self.robot.action_names)} but env {self.env_name!r} "
                f"expects {list(self.env.action_names)}; pick the robot the env was built for"
            )
        self.limits = self.robot.action_limits()
        self.planning_limits = planning_limits(self.limits, self.robot.gripper_indices, config.gripper_margin)
        self.fk = ForwardKinematics(self.robot)
        self.source = source
        self.render_config = RenderConfig(width=config.width, height=config.height, geom_groups=config.geom_groups)
        self.groups = self.robot.actuator_groups  # each arm and gripper planned on its own
        self.planner_spec = PlannerSpec(
            config.generator.method_spec(),
            self.planning_limits,
            self.groups,
            source.nominal_rate,
            config.generator.rate_out,
            ik_robot=config.robot if source.kind == "poses" else None,
            ik_posture_weight=config.ik.posture_weight,
        )
        self._local_planner = Planner(self.planner_spec)  # fails early on a bad method spec
        self.input_stage = InputStage(self.robot.action_dim, source.foreign_clock)
        self._opened = False
        self._planner: PlannerProcess | None = None
        self._drivers: dict[str, SimClockDriver | WallClockDriver] = {}

    @property
    def cameras(self) -> tuple[str, ...]:
        return tuple(self.config.cameras)

    def source_context(self, now: object) -> SourceContext:
        return SourceContext(
            action_names=tuple(self.robot.action_names),
            home_action=np.asarray(self.env.home_action, dtype=float),
            num_end_effectors=len(self.robot.end_effectors),
            gripper_indices=tuple(self.robot.gripper_indices),
            now=now,  # type: ignore[arg-type]
            env_name=self.env_name,
        )

    def open_source(self, now: object) -> None:
        self.source.open(self.source_context(now))
        self._opened = True

    @property
    def source_opened(self) -> bool:
        return self._opened

    def fk_action(self, action: np.ndarray) -> np.ndarray:
        return self.fk.from_action(action)

    def planner_process(self) -> PlannerProcess:
        """The session's planner process for the wall clock (started on first use, see ``planner_process``)."""
        if self._planner is None or not self._planner.alive:
            self._planner = PlannerProcess(self.planner_spec, self.config.generator.lookahead_s)
            self._drivers.pop("wall", None)
        return self._planner

    def driver(self, clock: SimClock | WallClock) -> SimClockDriver | WallClockDriver:
        """The session's command pipeline on ``clock`` (one per clock kind, built on first use)."""
        if clock.kind == "wall":
            planner: Planner | PlannerProcess = self.planner_process()
        else:
            planner = self._local_planner
        driver = self._drivers.get(clock.kind)
        if driver is None or driver.clock is not clock:
            gen = self.config.generator
            driver = make_driver(
                clock,
                self.source,
                self.input_stage,
                planner,
                self.planning_limits,
                self.limits,
                gen.rate_out,
                gen.watchdog_s,
                realtime=gen.realtime,
            )
            self._drivers[clock.kind] = driver
        return driver

    def describe(self) -> dict:
        lim = self.limits
        return {
            "robot": self.robot.name,
            "env": self.env_name,
            "method": self.config.generator.method_spec(),
            "rates": {
                "input_hz": self.source.nominal_rate,
                "output_hz": self.config.generator.rate_out,
                "dataset_fps": self.config.fps,
            },
            "limits": {
                "names": list(lim.names),
                "lower": lim.lower.tolist(),
                "upper": lim.upper.tolist(),
                "velocity": lim.velocity.tolist(),
                "acceleration": lim.acceleration.tolist(),
                "jerk": lim.jerk.tolist(),
            },
            "cameras": list(self.cameras),
            "image_size": [self.config.height, self.config.width],
            "actuator_groups": None if self.groups is None else [list(map(int, g)) for g in self.groups],
            "software": software(),
        }

    def close(self) -> None:
        try:
            if self._opened:
                self.source.close()
            if self._planner is not None:
                self._planner.close()
                self._planner = None
        finally:
            self.env.close()
