"""A fake serial-bus robot: a LeRobot ``Robot`` whose motors are simulated, and which time-stamps every write.

What a real bus robot (so101_follower, koch) does, without hardware: each ``send_action`` is one bus
transaction (``transaction_s`` outside the GIL) that sets the motors' goal positions, capped by LeRobot's
``ensure_safe_goal_position`` when ``max_relative_target`` is set; the motors follow their goal with a first
order position loop; ``get_observation`` reads the present positions (another transaction) and the latest
frame of an optional camera reader thread. Every write is logged (``perf_counter`` stamp, goal, present
position) and saved at ``disconnect`` with the disconnect's own stamp, so tests check the stream the
motors really received. A bus error is ``fail_at_write``: that write and every later one raise.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
from lerobot.robots.robot import Robot
from lerobot.robots.utils import ensure_safe_goal_position
from lerobot.utils.errors import DeviceNotConnectedError

from tests.lerobot_plugin.config_fake_bus_robot import FakeBusRobotConfig


class FakeBusRobot(Robot):
    config_class = FakeBusRobotConfig
    name = "uttg_test_fake_bus"

    def __init__(self, config: FakeBusRobotConfig) -> None:
        super().__init__(config)
        from uttg_collect.kinematics import load_robot

        self.config = config
        model = load_robot(config.model)
        self.keys = tuple(f"{name}.pos" for name in model.action_names)
        self.home = np.asarray(model.home_action, dtype=float)
        self.cameras: dict[str, Any] = {"cam": config.camera_size} if config.camera_size else {}
        self._connected = False
        self._bus = threading.Lock()  # the serial port: one transaction at a time
        self._goal = self.home.copy()
        self._present = self.home.copy()
        self._t_motor = 0.0
        self._log_t: list[float] = []
        self._log_goal: list[np.ndarray] = []
        self._log_present: list[np.ndarray] = []
        self._frame: np.ndarray | None = None
        self._camera_stop = threading.Event()
        self._camera: threading.Thread | None = None
        self.t_connect = self.t_disconnect = float("nan")

    @property
    def action_features(self) -> dict[str, type]:
        return dict.fromkeys(self.keys, float)

    @property
    def observation_features(self) -> dict[str, Any]:
        features: dict[str, Any] = dict.fromkeys(self.keys, float)
        if self.config.camera_size:
            features["cam"] = (*self.config.camera_size, 3)
        return features

    @property
    def is_connected(self) -> bool:
        return self._connected

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        """Simulated motors need no calibration."""

    def configure(self) -> None:
        """Nothing to configure."""

    def connect(self, calibrate: bool = True) -> None:
        import cv2  # noqa: F401  (here, as LeRobot's OpenCVCamera imports it, not first in the reader thread)

        self._connected = True
        self.t_connect = self._t_motor = time.perf_counter()
        if self.config.camera_size:
            self._camera = threading.Thread(target=self._camera_loop, name="fake-camera", daemon=True)
            self._camera.start()

    def _camera_loop(self) -> None:
        """A USB camera's reader thread (LeRobot's OpenCVCamera): a new frame every 1/fps, converted BGR -> RGB
        by OpenCV (outside the GIL, as there)."""
        import cv2

        height, width = self.config.camera_size or (0, 0)
        rng = np.random.default_rng(0)
        frames = [rng.integers(0, 255, (height, width, 3), dtype=np.uint8) for _ in range(2)]
        n = 0
        while not self._camera_stop.wait(1.0 / self.config.camera_fps):
            n += 1
            self._frame = cv2.cvtColor(frames[n % 2], cv2.COLOR_BGR2RGB)

    def _advance_motors(self, now: float) -> None:
        alpha = 1.0 - np.exp(-(now - self._t_motor) / self.config.tau_s)
        self._present = self._present + alpha * (self._goal - self._present)
        self._t_motor = now

    def _transaction(self) -> float:
        time.sleep(self.config.transaction_s)
        now = time.perf_counter()
        self._advance_motors(now)
        return now

    def send_action(self, action: dict[str, Any]) -> dict[str, float]:
        if not self._connected:
            raise DeviceNotConnectedError(f"{self} is not connected")
        stamp = time.perf_counter()
        fail = self.config.fail_at_write
        if fail is not None and len(self._log_t) >= fail:
            raise ConnectionError("Failed to write 'Goal_Position' on id_=3: [TxRxResult] There is no status packet!")
        goal = {key: float(action[key]) for key in self.keys}
        with self._bus:
            if self.config.max_relative_target is not None:
                present = dict(zip(self.keys, self._present.tolist(), strict=True))
                goal = ensure_safe_goal_position(
                    {key: (goal[key], present[key]) for key in self.keys}, float(self.config.max_relative_target)
                )
            self._transaction()
            self._goal = np.array([goal[key] for key in self.keys])
            self._log_t.append(stamp)
            self._log_goal.append(self._goal.copy())
            self._log_present.append(self._present.copy())
        return goal

    def get_observation(self) -> dict[str, Any]:
        if not self._connected:
            raise DeviceNotConnectedError(f"{self} is not connected")
        with self._bus:
            self._transaction()
            obs: dict[str, Any] = dict(zip(self.keys, self._present.tolist(), strict=True))
        if self.config.camera_size:
            frame = self._frame
            obs["cam"] = frame.copy() if frame is not None else np.zeros((*self.config.camera_size, 3), dtype=np.uint8)
        return obs

    def disconnect(self) -> None:
        if not self._connected:
            raise DeviceNotConnectedError(f"{self} is not connected")
        self.t_disconnect = time.perf_counter()
        self._connected = False
        self._camera_stop.set()
        if self._camera is not None:
            self._camera.join(2.0)
        if self.config.log_path:
            np.savez(
                self.config.log_path,
                t=np.asarray(self._log_t),
                goal=np.asarray(self._log_goal).reshape(len(self._log_t), len(self.keys)),
                present=np.asarray(self._log_present).reshape(len(self._log_t), len(self.keys)),
                t_connect=self.t_connect,
                t_disconnect=self.t_disconnect,
            )
