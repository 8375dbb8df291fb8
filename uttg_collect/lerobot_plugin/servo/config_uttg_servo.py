"""``--robot.type=uttg_servo``: UTTG in front of any LeRobot robot (the device is :mod:`.uttg_servo`).

    --robot.type=uttg_servo --robot.inner.type=so101_follower --robot.inner.port=/dev/ttyACM0
    --robot.robot_model=configs/robots/so101.yaml --robot.units=degrees --robot.generator.rate_out=200

``--robot.generator.*`` is the same :class:`~uttg_collect.settings.GeneratorSettings` as ``uttg-record``'s
``--generator.*`` and the teleoperator's ``--teleop.generator.*`` (mode, predict, method, rate_out,
watchdog_s); the limits come from the robot parameter file (``robot_model``). The inner robot's own
settings (``--robot.inner.max_relative_target``, cameras, ports) apply unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.robots.config import RobotConfig

from uttg_collect.lerobot_plugin.errors import PluginConfigError
from uttg_collect.lerobot_plugin.servo.inner_choice import InnerRobotChoice
from uttg_collect.settings import GeneratorSettings


@RobotConfig.register_subclass("uttg_servo")
@dataclass(kw_only=True)
class UttgServoConfig(RobotConfig):
    #: the robot that receives the commands (any LeRobot robot type but uttg_servo); its own fields as
    #: --robot.inner.*
    inner: InnerRobotChoice | None = None
    #: kinematic model for the limits: aloha, franka or a robot parameter file (uttg-config generate);
    #: default: the inner robot's own model when it is a uttg sim robot
    robot_model: str | None = None
    #: the trajectory generator: mode, predict, method, rate_out (commands per second to the inner robot),
    #: watchdog_s, lookahead_ms, realtime (the servo thread's scheduling, see docs/servo.md)
    generator: GeneratorSettings = field(default_factory=GeneratorSettings)
    #: the inner robot's action units: si (rad, m, gripper 0..1; uttg sim robots) or degrees (LeRobot arms
    #: with use_degrees=true: joints in degrees, gripper 0..100)
    units: str = "si"
    #: nominal rate of send_action (LeRobot's loop: --fps / --dataset.fps, or the policy's) [Hz]
    rate_in: float = 30.0
    #: connect() fails when the servo process is not ready within this time (it imports and plans) [s]
    start_timeout_s: float = 120.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.inner is None:
            raise PluginConfigError(
                "--robot.type=uttg_servo needs the robot it drives: give --robot.inner.type=<a LeRobot robot "
                "type> and its fields as --robot.inner.*"
            )
        if not (self.rate_in > 0):
            raise PluginConfigError(f"--robot.rate_in must be > 0 [Hz], got {self.rate_in!r}")
        if self.units not in ("si", "degrees"):
            raise PluginConfigError(f"--robot.units must be si or degrees, got {self.units!r}")
