"""The ``uttg_servo`` robot: UTTG between LeRobot's loop and any LeRobot robot.

LeRobot's loop (lerobot-teleoperate, -record with a teleoperator or a policy, -replay, -rollout) calls
``send_action`` at its own rate (30-60 Hz); each action is stamped and pushed into the command pipeline of
the servo process (:mod:`.host`), which writes the generated commands to the inner robot at ``rate_out`` on
its own schedule. ``get_observation`` is the inner robot's, read in the servo process under the bus lock.
``action_features`` / ``observation_features`` are the inner robot's, so datasets and policies see the
inner robot's names.

Safety (see docs/servo.md): actions stop -> the plan ends at rest within the limits and holds (the watchdog
logs the stall); a bus error -> logged once in the servo process, the servo stops, and the next
``send_action`` raises :class:`ServoStoppedError`; ``disconnect`` stops the servo before the inner robot
disconnects. The inner robot's own ``max_relative_target`` applies to every write.
"""

from __future__ import annotations

import logging
from functools import cached_property
from typing import Any

import numpy as np
from lerobot.robots.robot import Robot
from lerobot.utils.errors import DeviceAlreadyConnectedError, DeviceNotConnectedError

from uttg_collect.lerobot_plugin.episode_announcements import EpisodeAnnouncements
from uttg_collect.lerobot_plugin.errors import PluginConfigError
from uttg_collect.lerobot_plugin.registry import SIM_ROBOTS, SimRobotRegistry
from uttg_collect.lerobot_plugin.servo.config_uttg_servo import UttgServoConfig
from uttg_collect.lerobot_plugin.servo.servo_process import ServoError, ServoProcess

logger = logging.getLogger(__name__)


class ServoStoppedError(ServoError):
    """The servo stopped (a bus error, a dead planner); reconnect the robot after fixing the cause."""


class UttgServo(Robot):
    config_class = UttgServoConfig
    name = "uttg_servo"

    def __init__(self, config: UttgServoConfig, registry: SimRobotRegistry = SIM_ROBOTS) -> None:
        from lerobot.robots.utils import make_robot_from_config

        from uttg_collect.lerobot_plugin.servo.sim_inner import adapt_inner_config
        from uttg_collect.lerobot_plugin.servo.sim_link import ServoSimLink
        from uttg_collect.lerobot_plugin.sim_robot import UttgSimRobot

        super().__init__(config)
        self.config = config
        self.inner_config = adapt_inner_config(config.inner, config.generator.rate_out)
        # an unconnected inner robot: its features, cameras and (sim) description, as LeRobot asks for them
        # before connect(); the one that connects lives in the servo process
        self._described: Any = make_robot_from_config(self.inner_config)
        self.cameras = getattr(self._described, "cameras", {})
        self._registry = registry
        self._process: ServoProcess | None = None
        self._announcements: EpisodeAnnouncements | None = None
        self._link: ServoSimLink | None = None
        if isinstance(self._described, UttgSimRobot):
            self._link = ServoSimLink(self._described, lambda: self._require().request("snapshot"), self._connected)
            registry.register(self.inner_config.id, self._link)

    # ------------------------------------------------------------------ description
    @cached_property
    def _model(self) -> Any:
        from uttg_collect.kinematics import load_robot

        model = self.config.robot_model or getattr(self._described, "robot_model", None)
        if not model:
            raise PluginConfigError(
                f"uttg_servo needs the joint limits of {self.inner_config.type}: give --robot.robot_model (aloha, "
                "franka, or a robot parameter file made by `uttg-config generate --urdf ...`)"
            )
        return load_robot(model)

    @cached_property
    def _keys(self) -> tuple[str, ...]:
        from uttg_collect.lerobot_plugin.servo.joint_keys import inner_action_keys

        return inner_action_keys(
            self.inner_config.type, list(self._described.action_features), self._model.action_names
        )

    @cached_property
    def _scales(self) -> np.ndarray:
        from uttg_collect.lerobot_plugin.units import unit_scales

        return unit_scales(self._model.action_dim, self._model.gripper_indices, self.config.units)

    @property
    def action_features(self) -> dict[str, Any]:
        return dict(self._described.action_features)

    @property
    def observation_features(self) -> dict[str, Any]:
        return dict(self._described.observation_features)

    @property
    def is_connected(self) -> bool:
        return self._connected()

    def _connected(self) -> bool:
        return self._process is not None and self._process.alive

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        raise PluginConfigError(
            f"calibrate the inner robot itself: lerobot-calibrate --robot.type={self.inner_config.type} ..."
        )

    def configure(self) -> None:
        """The inner robot configures itself when it connects (in the servo process)."""

    # ------------------------------------------------------------------ life cycle
    def host_spec(self, calibrate: bool = True) -> Any:
        """What the servo process is started with (limits from the parameter file, generator settings)."""
        from uttg_collect.lerobot_plugin.servo.host import HostSpec
        from uttg_collect.methods import UnknownMethodError, make_follower
        from uttg_collect.pipeline.planner import PlannerSpec
        from uttg_collect.pipeline.rig import planning_limits

        model, generator = self._model, self.config.generator
        limits = planning_limits(model.action_limits(), model.gripper_indices, 1.0)
        method = generator.method_spec()
        try:
            make_follower(method, limits, self.config.rate_in, generator.rate_out, groups=model.actuator_groups)
        except (UnknownMethodError, ValueError) as err:
            raise PluginConfigError(f"--robot.generator.method/--robot.generator.mode: {err}") from err
        spec = PlannerSpec(method, limits, model.actuator_groups, self.config.rate_in, generator.rate_out)
        return HostSpec(
            inner=self.inner_config,
            planner=spec,
            robot_limits=model.action_limits(),
            keys=self._keys,
            scales=tuple(float(s) for s in self._scales),
            watchdog_s=generator.watchdog_s,
            lookahead_s=generator.lookahead_s,
            calibrate=calibrate,
            realtime=self.config.generator.realtime,
        )

    def connect(self, calibrate: bool = True) -> None:
        if self._process is not None:
            raise DeviceAlreadyConnectedError(f"{self} is already connected")
        spec = self.host_spec(calibrate)
        self._process = ServoProcess(spec, self.config.start_timeout_s)
        self._announcements = EpisodeAnnouncements(self._process.announce)
        self._announcements.install()
        logger.info(
            "uttg_servo connected: %s -> %s at %g Hz (servo process started in %.1f s)",
            spec.planner.method,
            self.inner_config.type,
            spec.planner.rate_out,
            self._process.start_s,
        )

    def disconnect(self) -> None:
        if self._process is None:
            raise DeviceNotConnectedError(f"{self} is not connected")
        process, self._process = self._process, None
        if self._announcements is not None:
            self._announcements.remove()
            self._announcements = None
        summary = process.close()
        logger.info("uttg_servo disconnected: %s", summary)

    # ------------------------------------------------------------------ control
    def _require(self) -> ServoProcess:
        if self._process is None:
            raise DeviceNotConnectedError(f"{self} is not connected; call connect() first")
        return self._process

    def get_observation(self) -> dict[str, Any]:
        return self._require().request("obs")

    def send_action(self, action: dict[str, Any]) -> dict[str, Any]:
        """Push ``action`` (the inner robot's keys and units) into the pipeline; returns it as pushed."""
        process = self._require()
        if process.failed.is_set() or not process.alive:
            why = process.request("failure") if process.alive else "the servo process exited"
            raise ServoStoppedError(
                f"uttg_servo stopped sending commands: {why}. Fix the cause and reconnect the robot "
                "(restart the LeRobot command)"
            )
        values = []
        missing = []
        for key in self._keys:
            value = action.get(key)
            if value is None:
                missing.append(key)
                continue
            values.append(float(value.item() if hasattr(value, "item") else value))
        if missing:
            raise PluginConfigError(
                f"uttg_servo: action has no value for {missing}; it needs every key of action_features "
                f"{list(self._keys)} (got {sorted(action)})"
            )
        q = np.asarray(values, dtype=float)
        process.push(q / self._scales)
        return dict(zip(self._keys, q.tolist(), strict=True))

    def servo_stats(self) -> dict[str, Any]:
        """Writes, send lateness and write time of each tick (newest last), pipeline counters."""
        return self._require().request("stats")
