"""``--source.type webxr``: phones and XR headsets as pose sources, through the project's own WebXR page.

The page (``assets/``) sends each XR frame's input poses with the frame's time; the server (:mod:`server`)
validates them and keeps a per-connection clock estimate (:mod:`clock_sync`); this source turns them into
:class:`Sample` objects:

- the stamp is the device's frame time mapped onto the pipeline clock with the estimated offset (not the
  arrival: Wi-Fi jitter must not become motion jitter). Stamps are kept increasing and never later than the
  arrival; a pose that comes before the first pong is dropped (``dropped_unsynced``);
- each arm follows its hand through a clutch (:mod:`clutch`: hold to move, ``scale``, pose-jump rejection);
  ALOHA's left/right arms follow the left/right controller or hand; a phone (or a single-arm robot) drives
  ``--source.arm``;
- the gripper comes from the trigger/slider (``grip``) or the pinch distance: at or below
  :data:`PINCH_CLOSED_M` closed, at or above :data:`PINCH_OPEN_M` open, linear between;
- TCP targets beyond an arm's reach (URDF + ``workspace_margin_m``) are pulled back onto it
  (``clamped_to_workspace``): the operator keeps moving, the target stays reachable.

Counters (``stats``): ``received`` = ``accepted`` + every ``dropped_<kind>`` (+ ``pongs``, ``hellos``,
``errors``); refused connections in ``refused_token`` / ``refused_busy``. ``describe()`` adds the clock
estimate (offset, RTT), which the episode metadata stores under ``source.clock``.
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path

import numpy as np

from uttg_collect.sources.base import EpisodeContext, Sample, Source, SourceConfigError, SourceContext
from uttg_collect.sources.inbox import SampleInbox
from uttg_collect.sources.pose_codec import Workspace
from uttg_collect.sources.webxr.announce import announce, page_url
from uttg_collect.sources.webxr.clock_sync import ClockSync
from uttg_collect.sources.webxr.clutch import ArmClutch, base_from_xr
from uttg_collect.sources.webxr.codec import DECODE_KINDS, MAX_MESSAGE_BYTES, PoseMessage
from uttg_collect.sources.webxr.security import Certificate, certificate, is_loopback, new_token
from uttg_collect.sources.webxr.server import PING_INTERVAL_S, PageServer

logger = logging.getLogger(__name__)

PINCH_CLOSED_M, PINCH_OPEN_M = 0.015, 0.08
INBOX_SIZE = 4096
DROP_KINDS = (*DECODE_KINDS, "bad_pong", "unsynced", "out_of_order", "pose_jump", "unmapped_hand")
STAT_KEYS = (
    "received",
    "accepted",
    *[f"dropped_{k}" for k in DROP_KINDS],
    "pongs",
    "hellos",
    "errors",
    "refused_token",
    "refused_busy",
    "takeovers",
    "clamped_to_workspace",
    "inbox_overflow",
)


def pinch_opening(distance_m: float) -> float:
    """Gripper opening 0..1 from the thumb-tip to index-tip distance (see module docstring)."""
    return float(np.clip((distance_m - PINCH_CLOSED_M) / (PINCH_OPEN_M - PINCH_CLOSED_M), 0.0, 1.0))


class WebXRSource(Source):
    name = "webxr"
    kind = "poses"
    live = True
    foreign_clock = False  # stamps are mapped here, with the ping/pong estimate

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 8443,
        rate_hz: float = 60.0,
        token: str | None = None,
        tls: bool | None = None,
        cert_dir: str | None = None,
        allow_takeover: bool = False,
        scale: float = 1.0,
        arm: str = "right",
        operator_yaw_deg: float = 0.0,
        workspace_margin_m: float = 0.25,
        robot: str | None = None,
        max_message: int = MAX_MESSAGE_BYTES,
        show_qr: bool = True,
        ping_interval_s: float = PING_INTERVAL_S,
    ) -> None:
        super().__init__()
        exposed = not is_loopback(host)
        if tls is None:
            tls = exposed
        if exposed and not tls:
            raise SourceConfigError(
                f"webxr: binding {host!r} exposes the robot to the network, which needs TLS; "
                "drop --source.tls false (a self-signed certificate is generated), or bind 127.0.0.1"
            )
        if not 0 <= port <= 65535 or not rate_hz > 0:
            raise SourceConfigError(f"webxr: bad --source.port {port} or --source.rate_hz {rate_hz}")
        if not 0.01 <= scale <= 10.0:
            raise SourceConfigError(
                f"webxr: --source.scale must be 0.01 .. 10 (hand metres per robot metre), got {scale}"
            )
        if arm not in ("left", "right"):
            raise SourceConfigError(f"webxr: --source.arm must be 'left' or 'right', got {arm!r}")
        if not 256 <= max_message <= MAX_MESSAGE_BYTES * 8:
            raise SourceConfigError(f"webxr: --source.max_message must be 256 .. {MAX_MESSAGE_BYTES * 8} bytes")
        if not 0 <= workspace_margin_m < float("inf"):
            raise SourceConfigError(f"webxr: --source.workspace_margin_m must be >= 0 m, got {workspace_margin_m}")
        self.host, self.port, self.rate_hz = host, int(port), float(rate_hz)
        self.token = token if token is not None else new_token()
        self.tls, self.cert_dir, self.allow_takeover = bool(tls), cert_dir, allow_takeover
        self.scale, self.arm, self.workspace_margin_m, self.robot = float(scale), arm, workspace_margin_m, robot
        self.r_bd = base_from_xr(operator_yaw_deg)
        self.max_message, self.show_qr, self.ping_interval_s = max_message, show_qr, ping_interval_s
        self.certificate: Certificate | None = None
        self.url = ""
        self.device = ""
        self.stats = {key: 0 for key in STAT_KEYS}
        self._inbox = SampleInbox(maxlen=INBOX_SIZE)
        self._lock = threading.Lock()
        self._server: PageServer | None = None
        self._sync: ClockSync | None = None
        self._clutches: list[ArmClutch] = []
        self._grippers = np.zeros(0)
        self._last: tuple[int, float] | None = None  # (seq, device t) of the last accepted pose
        self._last_stamp = -np.inf
        self._seq = 0

    @property
    def nominal_rate(self) -> float:
        return self.rate_hz

    # ---- life cycle ----------------------------------------------------------------------------------------
    def open(self, context: SourceContext) -> None:
        super().open(context)
        self.workspace = self._workspace(context)
        n = context.num_end_effectors
        self._clutches = [ArmClutch(np.eye(4), self.scale, self.r_bd) for _ in range(n)]
        self._grippers = np.ones(context.num_grippers)
        ssl_context = None
        if self.tls:
            self.certificate = certificate(self.host, None if self.cert_dir is None else Path(self.cert_dir))
            ssl_context = self.certificate.ssl_context()
        self._server = PageServer(
            self.host,
            self.port,
            self.token,
            self._on_pose,
            self.count,
            ssl_context,
            self.allow_takeover,
            self.max_message,
            self._on_hello,
            self.ping_interval_s,
        )
        self.port = self._server.start()
        self.url = page_url("https" if self.tls else "http", self.host, self.port, self.token)
        announce(self.url, self.certificate, qr=self.show_qr)

    def _workspace(self, context: SourceContext) -> Workspace:
        from uttg_collect.kinematics.workspace import reaches_for

        n = context.num_end_effectors
        try:
            reaches = reaches_for(self.robot, context.action_names, n)
        except ValueError as err:
            raise SourceConfigError(f"webxr: cannot bound the workspace by robot {self.robot!r}: {err}") from err
        if reaches is None:
            return Workspace(np.zeros((n, 3)), np.full(n, np.inf))
        return Workspace(
            np.stack([r.center for r in reaches]), np.array([r.reach for r in reaches]) + self.workspace_margin_m
        )

    def start_episode(self, episode: EpisodeContext) -> None:
        tcp = np.asarray(episode.scene.tcp_poses(), dtype=float)
        measured = np.asarray(episode.scene.measured_action(), dtype=float)
        with self._lock:
            for clutch, pose in zip(self._clutches, tcp, strict=True):
                clutch.reset(pose)
            self._grippers = np.clip(measured[list(self.context.gripper_indices)], 0.0, 1.0)
            self._last_stamp = -np.inf  # the pipeline clock restarts with the episode
        self.discard_pending()

    def poll(self, now: float) -> list[Sample]:
        return self._inbox.drain()

    def wait(self, timeout: float) -> None:
        self._inbox.wait(timeout)

    def close(self) -> None:
        if self._server is not None:
            self._server.stop()
            self._server = None

    def describe(self) -> dict:
        info = super().describe()
        info.update(host=self.host, port=self.port, tls=self.tls, device=self.device, scale=self.scale)
        if self.certificate is not None:
            info["certificate_sha256"] = self.certificate.fingerprint
        sync = self._sync
        info["clock"] = sync.summary() if sync is not None else None
        return info

    # ---- messages (server thread) --------------------------------------------------------------------------
    def _on_hello(self, device: str, user_agent: str) -> None:
        self.device = device
        logger.info("webxr: %s connected (%s)", device, user_agent[:80])

    def _drop(self, kind: str) -> None:
        self.count(f"dropped_{kind}")

    def _arm_of(self, hand: str) -> int | None:
        n = len(self._clutches)
        if n == 2:
            return {"left": 0, "right": 1}.get(hand, 0 if self.arm == "left" else 1)
        if n == 1:
            return 0 if hand in (self.arm, "none") else None
        return None

    def _on_pose(self, msg: PoseMessage, arrival_perf: float, sync: ClockSync) -> None:
        if sync is not self._sync:  # a new connection: a new device clock and a new stream
            self._sync, self._last = sync, None
            with self._lock:
                for clutch in self._clutches:
                    clutch.reset(clutch.target)
        if not sync.ready:
            self._drop("unsynced")
            return
        if self._last is not None and (msg.seq <= self._last[0] or msg.t <= self._last[1]):
            self._drop("out_of_order")
            return
        epoch = time.perf_counter() - self.context.now()  # perf_counter at pipeline time 0
        arrival = arrival_perf - epoch
        stamp = min(sync.to_server(msg.t) - epoch, arrival)
        with self._lock:
            outcome = self._apply(msg)
        if outcome is not None:
            self._drop(outcome)
            return
        self._last = (msg.seq, msg.t)
        stamp = max(stamp, self._last_stamp + 1e-6)
        self._last_stamp = stamp
        self._seq += 1
        with self._lock:
            poses = np.stack([c.target for c in self._clutches])
            gripper = self._grippers.copy() if len(self._grippers) else None
        if self._inbox.put(Sample(t=stamp, t_arrival=arrival, poses=poses, gripper=gripper, seq=msg.seq)):
            self.count("inbox_overflow")
        self.count("accepted")

    def _apply(self, msg: PoseMessage) -> str | None:
        """Move the clutches and grippers by the message; a drop kind when it must not be used."""
        mapped = [(self._arm_of(i.hand), i) for i in msg.inputs]
        if all(arm is None for arm, _ in mapped):
            return "unmapped_hand"
        if any(arm is not None and self._clutches[arm].jumped(i.pose, msg.t) for arm, i in mapped):
            for arm, item in mapped:  # the next message is compared with these poses, and re-anchors
                if arm is not None:
                    self._clutches[arm].glitch(item.pose, msg.t)
            return "pose_jump"
        for arm, item in mapped:
            if arm is None:
                continue
            clutch = self._clutches[arm]
            if clutch.update(item.pose, item.clutch, msg.t):
                self._clamp(arm)
            opening = item.grip if item.grip is not None else None
            if opening is None and item.pinch_m is not None:
                opening = pinch_opening(item.pinch_m)
            if opening is not None and len(self._grippers) == len(self._clutches):
                self._grippers[arm] = opening
        return None

    def _clamp(self, arm: int) -> None:
        clutch = self._clutches[arm]
        center, radius = self.workspace.centers[arm], self.workspace.radii[arm]
        offset = clutch.target[:3, 3] - center
        distance = float(np.linalg.norm(offset))
        if distance > radius:
            clutch.target[:3, 3] = center + offset * (radius / distance)
            self.count("clamped_to_workspace")
