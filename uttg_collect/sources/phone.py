"""LeRobot's own ``phone`` teleoperator as a pose source: ``--source.type leader --source.teleop.type=phone``.

Existing LeRobot phone users (the HEBI Mobile I/O app on iOS, the ``teleop`` WebXR page on Android) get PlaCo
IK and the UTTG generator without changing their setup. The reading is LeRobot's ``Phone.get_action()``
(pose relative to its calibration, the enable button), turned into robot axes by LeRobot's own
``MapPhoneActionToRobotAction`` step, so the axes are the ones LeRobot's phone examples use. What this module
adds is what a pose source needs on top:

- a clutch (:class:`~uttg_collect.sources.webxr.clutch.ArmClutch`): while the phone's enable input is held
  the arm follows the phone's motion *relative to the pose at engage*, position and orientation, re-anchored
  at every engage (LeRobot re-anchors only the position), times ``scale``;
- pose-jump rejection with the WebXR source's thresholds (counted as ``dropped_pose_jump``);
- a gripper: LeRobot's ``gripper_vel`` (Android: button A closes, B opens; iOS: slider a3) integrated at
  ``gripper_speed`` openings per second into the normalized 0 (closed) .. 1 (open) gripper.

**Time stamps are arrivals.** LeRobot's phone readings carry no device time, and ``get_action()`` returns
only the newest pose; the leader thread stamps each reading when it reads it. Wi-Fi jitter therefore reaches
the generator as timing jitter (docs/webxr.md measures what that costs); ``--source.type webxr`` stamps on the
device instead. **Security is LeRobot's**: the Android path's ``teleop`` server listens on 0.0.0.0:4443 with
no access token, so anyone on the network can drive the arm; use it on a trusted network only.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from uttg_collect.sources.base import EpisodeContext, Sample, SourceConfigError, SourceContext, SourceStartError
from uttg_collect.sources.leader import LeaderSource
from uttg_collect.sources.webxr.clutch import ArmClutch

logger = logging.getLogger(__name__)

#: the keys of LeRobot's ``Phone.get_action()``
PHONE_KEYS = ("phone.pos", "phone.rot", "phone.raw_inputs", "phone.enabled")
#: longest gap between readings that still integrates the gripper velocity [s] (a stall is not a push)
MAX_GRIPPER_DT_S = 0.1


class PhoneMapper:
    """LeRobot phone readings -> TCP pose targets ``(E, 4, 4)`` + grippers ``(G,)`` (see module docstring)."""

    def __init__(self, phone_os: Any, arm: str = "right", scale: float = 1.0, gripper_speed: float = 1.0) -> None:
        from lerobot.teleoperators.phone.phone_processor import MapPhoneActionToRobotAction

        if arm not in ("left", "right"):
            raise SourceConfigError(f"leader phone: --source.phone.arm must be 'left' or 'right', got {arm!r}")
        if not 0.01 <= scale <= 10.0:
            raise SourceConfigError(f"leader phone: --source.phone.scale must be 0.01 .. 10, got {scale}")
        if not 0.0 < gripper_speed <= 20.0:
            raise SourceConfigError(
                f"leader phone: --source.phone.gripper_speed must be in (0, 20] openings/s, got {gripper_speed}"
            )
        self.step = MapPhoneActionToRobotAction(platform=phone_os)
        self.arm, self.scale, self.gripper_speed = arm, float(scale), float(gripper_speed)
        self.clutches: list[ArmClutch] = []
        self.arm_index = 0
        self.grippers = np.zeros(0)
        self._last_t: float | None = None
        self._engaged = False

    def check(self, reading: Mapping[str, object]) -> None:
        """A reading is LeRobot's phone action, or ``{}`` (no pose yet); anything else is not a phone."""
        missing = [k for k in PHONE_KEYS if k not in reading]
        if reading and missing:
            raise SourceStartError(
                f"leader phone: the teleoperator's readings lack {missing} (it sends {sorted(reading)}); "
                "--source.teleop.type=phone expects LeRobot's Phone teleoperator"
            )

    def start(self, tcp_poses: np.ndarray, grippers: np.ndarray) -> None:
        """New episode: every arm holds its measured TCP pose until the phone engages."""
        tcp = np.asarray(tcp_poses, dtype=float)
        self.clutches = [ArmClutch(pose, self.scale, r_bd=np.eye(3)) for pose in tcp]
        self.arm_index = 0 if len(tcp) == 1 or self.arm == "left" else 1
        self.grippers = np.clip(np.asarray(grippers, dtype=float), 0.0, 1.0)
        self._last_t, self._engaged = None, False

    def map(self, reading: Mapping[str, object], t: float) -> tuple[np.ndarray, np.ndarray | None] | str:
        """Targets for the reading taken at ``t`` [s], or the drop kind when it moves nothing."""
        if not self.clutches:
            raise RuntimeError("PhoneMapper.start() must be called before map()")
        if not reading:
            return "no_pose"  # LeRobot returns {} before the phone is tracked and calibrated
        robot = self.step.action(dict(reading))  # LeRobot's axes: target_x/y/z, rotvec target_wx/wy/wz
        device = np.eye(4)
        device[:3, 3] = [float(robot["target_x"]), float(robot["target_y"]), float(robot["target_z"])]
        rotvec = np.array([float(robot["target_wx"]), float(robot["target_wy"]), float(robot["target_wz"])])
        if not (np.isfinite(device).all() and np.isfinite(rotvec).all()):
            return "non_finite"
        device[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
        self._grip(float(robot["gripper_vel"]), t)
        clutch = self.clutches[self.arm_index]
        engaged = bool(robot["enabled"])
        if not engaged:
            if self._engaged:
                clutch.reset(clutch.target)  # released: the next engage re-anchors, no jump check across it
            self._engaged = False
        else:
            if self._engaged and clutch.jumped(device, t):
                clutch.glitch(device, t)
                return "pose_jump"
            clutch.update(device, True, t)
            self._engaged = True
        poses = np.stack([c.target for c in self.clutches])
        return poses, (self.grippers.copy() if len(self.grippers) else None)

    def _grip(self, velocity: float, t: float) -> None:
        dt = 0.0 if self._last_t is None else min(max(t - self._last_t, 0.0), MAX_GRIPPER_DT_S)
        self._last_t = t
        if len(self.grippers) and np.isfinite(velocity):
            g = self.arm_index if len(self.grippers) > self.arm_index else 0
            # positive gripper_vel closes (LeRobot's SO100 convention); 1 = open here
            self.grippers[g] = float(np.clip(self.grippers[g] - self.gripper_speed * velocity * dt, 0.0, 1.0))


class PhoneSource(LeaderSource):
    """A :class:`LeaderSource` whose device is LeRobot's ``Phone`` and whose samples are pose targets."""

    name = "leader"

    def __init__(self, mapper: PhoneMapper, teleop_config: Any | None = None, teleop: Any | None = None, **kw) -> None:
        super().__init__(mapper, teleop_config=teleop_config, teleop=teleop, **kw)  # type: ignore[arg-type]
        self.phone = mapper
        self.kind = "poses"
        self.stats.update(no_pose=0, dropped_pose_jump=0, dropped_non_finite=0)

    def open(self, context: SourceContext) -> None:
        if self.teleop is None:
            from lerobot.teleoperators import make_teleoperator_from_config

            try:
                self.teleop = make_teleoperator_from_config(self.teleop_config)
            except Exception as err:  # LeRobot raises ImportError without lerobot[phone]
                raise SourceStartError(
                    f"leader phone: cannot create LeRobot's phone teleoperator ({err}); install the phone extra: "
                    "uv sync --extra phone (or pip install 'lerobot[phone]')"
                ) from err
        if not self.teleop.is_connected:
            logger.warning(
                "leader phone: LeRobot's phone server has no access control (Android: 0.0.0.0:4443); "
                "use a trusted network, or --source.type webxr (TLS, token, device time stamps)"
            )
            logger.info("leader phone: waiting for LeRobot's phone calibration (hold the phone, press enable)")
            try:
                self.teleop.connect()  # Phone.connect() takes no calibrate flag and calibrates itself
            except Exception as err:
                raise SourceStartError(f"leader phone: cannot connect: {type(err).__name__}: {err}") from err
        super().open(context)

    def start_episode(self, episode: EpisodeContext) -> None:
        measured = np.asarray(episode.scene.measured_action(), dtype=float)
        self.phone.start(episode.scene.tcp_poses(), measured[list(self.context.gripper_indices)])
        self.discard_pending()

    def _emit(self, reading: dict, stamp: float, arrival: float) -> None:
        self.count("readings")
        if not self.phone.clutches:
            return  # between open() and the first episode: nothing to move yet
        try:
            out = self.phone.map(reading, stamp)
        except (KeyError, ValueError, TypeError) as err:
            self.count("map_errors")
            if self.stats["map_errors"] <= 3:
                logger.warning("leader phone: reading not usable (%s)", err)
            return
        if isinstance(out, str):
            self.count(out if out == "no_pose" else f"dropped_{out}")
            return
        poses, gripper = out
        self._inbox.put(Sample(t=stamp, t_arrival=arrival, poses=poses, gripper=gripper, seq=self._seq))
        self._seq += 1

    def describe(self) -> dict:
        info = super().describe()
        info.update(mapping="phone", stamps="arrival", arm=self.phone.arm, scale=self.phone.scale)
        return info
