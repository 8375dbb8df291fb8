"""Config of the fake serial-bus robot of the servo tests (device in ``fake_bus_robot``: LeRobot's factory
maps ``config_fake_bus_robot`` to it, as for any third-party robot)."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.robots.config import RobotConfig


@RobotConfig.register_subclass("uttg_test_fake_bus")
@dataclass(kw_only=True)
class FakeBusRobotConfig(RobotConfig):
    #: robot parameter file whose actions the motors are (keys "<action>.pos", SI units)
    model: str = "franka"
    #: every write (time stamp, goal, present position) is saved here as .npz at disconnect
    log_path: str = ""
    #: duration of one bus transaction (a write or a read), spent outside the GIL as a serial port is [s]
    transaction_s: float = 0.0003
    #: time constant of the motors' position loop [s]
    tau_s: float = 0.02
    #: the write with this index (0-based) raises ConnectionError, and every later one too (cable pulled)
    fail_at_write: int | None = None
    #: LeRobot's per-write safety cap (ensure_safe_goal_position), as the real arms have it
    max_relative_target: float | None = None
    #: a camera of this (height, width) whose reader thread produces frames at camera_fps (None: no camera)
    camera_size: tuple[int, int] | None = None
    camera_fps: float = 30.0
