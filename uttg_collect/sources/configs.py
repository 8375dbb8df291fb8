"""Draccus configs of the input sources (``--source.type scripted|replay|pose_stream|webxr|leader``).

LeRobot's convention: one dataclass per choice, registered by name; its fields become
``--source.<field>`` flags and YAML keys. The leader's ``teleop`` field is LeRobot's own
``TeleoperatorConfig`` choice, so ``--source.teleop.type=so101_leader --source.teleop.port=...`` works as in
``lerobot-record``. Building the source objects is the pipeline's job (``pipeline.source_factory``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import draccus
from lerobot.teleoperators.config import TeleoperatorConfig

from uttg_collect.sources.joint_map import JointMapEntry
from uttg_collect.sources.scripted.noise import NoiseConfig


@dataclass
class SourceConfig(draccus.ChoiceRegistry):
    @property
    def type(self) -> str:
        return self.get_choice_name(self.__class__)


@SourceConfig.register_subclass("scripted")
@dataclass
class ScriptedSourceConfig(SourceConfig):
    """Virtual operator solving the env's task (ALOHA transfer cube, Franka pick) through pose targets."""

    rate_hz: float = 25.0
    #: constant transport delay of every sample [ms]
    latency_ms: float = 0.0
    noise: NoiseConfig = field(default_factory=NoiseConfig)


@SourceConfig.register_subclass("replay")
@dataclass
class ReplaySourceConfig(SourceConfig):
    """A recorded stream: ``path`` (.npz) or a LeRobot dataset (``repo_id`` [+ ``root``]) action column."""

    path: str | None = None
    repo_id: str | None = None
    root: str | None = None
    #: recorded episodes to play (cycled); default: all
    episodes: list[int] | None = None
    #: input rate the pipeline sees [Hz]; default: the recording's own
    rate_hz: float | None = None
    delay_ms: float = 0.0
    jitter_ms: float = 0.0
    #: start each episode from the recorded episode's initial scene when the recording has it
    use_recorded_scene: bool = True


@SourceConfig.register_subclass("pose_stream")
@dataclass
class PoseStreamSourceConfig(SourceConfig):
    """UDP JSON pose datagrams (schema in ``uttg_collect.sources.pose_codec``)."""

    host: str = "127.0.0.1"
    port: int = 5005
    #: nominal input rate of the sender [Hz] (the generator's input period)
    rate_hz: float = 30.0
    #: file holding the shared secret (required for a non-loopback host); else the env var below
    secret_file: str | None = None
    secret_env: str = "UTTG_POSE_SECRET"
    max_datagram: int = 8192
    #: largest distance of a TCP target from its arm's base [m] (farther datagrams are dropped and counted as
    #: ``dropped_out_of_workspace``); unset: the robot's reach from its URDF + ``workspace_margin_m``
    workspace_radius_m: float | None = None
    #: how far beyond the robot's reach a target may be [m] (an operator's hand overshooting); IK tracks it
    #: as closely as the arm allows
    workspace_margin_m: float = 0.25
    #: pose of the sender's frame in the robot base frame
    base_from_sender_xyz: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    base_from_sender_rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@SourceConfig.register_subclass("webxr")
@dataclass
class WebXRSourceConfig(SourceConfig):
    """A phone or XR headset through the project's WebXR page (``uttg_collect.sources.webxr``, docs/webxr.md)."""

    #: 127.0.0.1: this machine only (a headset via ``adb reverse``); 0.0.0.0 or a LAN address for a phone on
    #: Wi-Fi, which requires TLS
    host: str = "127.0.0.1"
    port: int = 8443
    #: nominal frame rate of the device [Hz] (the generator's input period): phones ~30-60, headsets 72-120
    rate_hz: float = 60.0
    #: serve HTTPS/WSS with a self-signed certificate; unset: on for any non-loopback host (required there)
    tls: bool | None = None
    #: where the certificate is kept (default ~/.cache/uttg_collect/webxr)
    cert_dir: str | None = None
    #: file holding a fixed access token (a bookmarked URL keeps working); default: a new random token per run
    token_file: str | None = None
    #: let a second device take over from the connected one (default: it is refused and counted)
    allow_takeover: bool = False
    #: robot metres per hand metre while the clutch is held
    scale: float = 1.0
    #: the arm a phone (or one hand on a single-arm robot) drives: left | right
    arm: str = "right"
    #: which way the operator faces, turned from the robot's +x about its z axis [deg]
    operator_yaw_deg: float = 0.0
    #: how far beyond the arm's reach a target may go before it is pulled back [m]
    workspace_margin_m: float = 0.25
    #: largest message accepted [bytes]; larger ones are dropped and counted
    max_message: int = 8192
    #: print a QR code of the URL in the terminal
    show_qr: bool = True


@dataclass
class PhoneOptions:
    """``--source.teleop.type=phone``: how LeRobot's phone pose drives the robot (``sources.phone``)."""

    #: the arm the phone drives on a bimanual robot: left | right
    arm: str = "right"
    #: robot metres per phone metre while enabled
    scale: float = 1.0
    #: gripper openings per second at full gripper_vel (Android: button A closes, B opens)
    gripper_speed: float = 1.0


@SourceConfig.register_subclass("leader")
@dataclass
class LeaderSourceConfig(SourceConfig):
    """A LeRobot teleoperator (leader arm, or LeRobot's ``phone`` through IK) polled on its own thread."""

    teleop: TeleoperatorConfig | None = None
    #: "joints" (same kinematics, joint_map) or "fk" (leader FK -> follower IK)
    mapping: str = "joints"
    joint_map: list[JointMapEntry] = field(default_factory=list)
    #: fk mapping: the leader's robot parameter file (``uttg-config generate``) or a known robot name
    leader_robot: str | None = None
    #: fk mapping: "relative" (follower moves as the leader moves from the episode start) or "absolute"
    anchor: str = "relative"
    base_from_leader_xyz: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    base_from_leader_rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rate_hz: float = 50.0
    calibrate: bool = False
    #: used only with --source.teleop.type=phone
    phone: PhoneOptions = field(default_factory=PhoneOptions)
