"""The pose-stream source: hand/wrist poses from a headset or tracker as UDP datagrams (:mod:`pose_codec`).

Safety by default: it binds 127.0.0.1. Binding any other address requires a shared secret (at least 16
bytes), and then every datagram must carry a valid HMAC-SHA256. Nothing a sender does can crash the receiver
thread or silence the stream; every datagram is counted once in ``stats``: ``received`` = ``accepted`` + the
``dropped_<kind>`` counters + ``errors`` (kinds: ``unauthenticated``, ``oversize``, the codec's
``pose_codec.DECODE_KINDS``, ``replayed``, ``out_of_order``, ``implausible_seq``, ``implausible_time``).

Poses are checked by physics in the codec: each TCP target must lie within its arm's reach (the robot's URDF,
``kinematics.workspace``) + ``workspace_margin_m``, or within ``workspace_radius_m`` of the arm's base when
that is set.

**Sequencing and re-synchronization.** The receiver follows one *track*: the last accepted ``(seq, t,
arrival)`` and an offset estimate ``min(arrival - t)`` that may creep by :data:`OFFSET_DRIFT` s/s (the
pipeline's own ``ClockMapper`` rule). A valid datagram fits the track when

- its stamp mapped to the receiver clock lies within [-:data:`MAX_LATENCY_S`, +:data:`MAX_LEAD_S`] of its
  arrival (else ``implausible_time``),
- its ``seq`` moved by at most :data:`MAX_SEQ_RATE` x (seconds since the last accepted datagram + 1)
  (nanosecond counters pass; ``2**62`` never does; else ``implausible_seq``),
- ``seq`` and ``t`` both increase (else ``out_of_order``), and ``seq`` is not among the last
  :data:`REPLAY_WINDOW` accepted ones (else ``replayed``).

A datagram that does not fit is dropped and counted, so one poisoned datagram changes nothing. A sender
that really restarted (``seq``/``t`` reset backwards or jumped forwards) is followed again as soon as either

- :data:`RESYNC_COUNT` (3) consecutive non-fitting datagrams fit *each other* by the same rules (the third
  one is accepted and starts the new track; the first two stay counted as dropped), or
- a valid datagram comes after :data:`RESYNC_GAP_S` (1 s) without any accepted one (it starts the new track).

Each re-synchronization is counted in ``stats["resyncs"]``. With a secret, a new track must have a ``seq``
above every ``seq`` ever accepted (so a captured datagram can never be replayed; senders should use
microseconds since the epoch as documented in ``pose_codec``); unauthenticated (loopback) streams may also
restart with a smaller ``seq``, and then the replay window is cleared.

The first track's stamps are handed on as the sender sent them (``Sample.t``, the sender's clock; the
pipeline maps it, ``foreign_clock``). After a re-synchronization they are re-based so that they continue the
handed-on timeline by the elapsed arrival time: the stamps the pipeline sees keep increasing and keep their
offset to the receiver clock, so its clock mapping and the follower's out-of-order check are not poisoned.
"""

from __future__ import annotations

import ipaddress
import logging
import socket
import struct
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from uttg_collect.sources.base import EpisodeContext, Sample, Source, SourceConfigError, SourceContext, SourceStartError
from uttg_collect.sources.inbox import SampleInbox
from uttg_collect.sources.pose_codec import (
    DECODE_KINDS,
    MAX_BODY_BYTES,
    DatagramError,
    Workspace,
    decode,
    split_mac,
    verify,
)

logger = logging.getLogger(__name__)

MIN_SECRET_BYTES = 16
REPLAY_WINDOW = 4096
#: consecutive mutually consistent datagrams that re-synchronize the receiver to a restarted sender
RESYNC_COUNT = 3
#: seconds without an accepted datagram after which the next valid one starts a new track
RESYNC_GAP_S = 1.0
#: a datagram whose mapped stamp is older than its arrival by more than this [s] does not fit the track
MAX_LATENCY_S = 1.0
#: ... or newer than its arrival by more than this [s] (the sender's clock jumped)
MAX_LEAD_S = 0.5
#: largest plausible ``seq`` increase per second (a nanosecond counter)
MAX_SEQ_RATE = 1e9
#: how fast the offset estimate may grow [s/s] (sender clock drift), as ``pipeline.clocks.ClockMapper``
OFFSET_DRIFT = 1e-4
#: default distance beyond the robot's reach that TCP targets may be [m] (an operator overshooting)
WORKSPACE_MARGIN_M = 0.25
#: samples kept for the pipeline between polls; older ones are dropped (``inbox_overflow``) under a flood
INBOX_SIZE = 4096
#: Linux ``SO_TIMESTAMPNS`` (not exported by the socket module): the kernel stamps each datagram's arrival
SO_TIMESTAMPNS = 35
#: kernel stamps older than this [s] are not trusted (the wall clock jumped) and the processing time is used
MAX_KERNEL_AGE_S = 10.0
#: drop counters the source always reports (0 when nothing was dropped)
DROP_KINDS = ("unauthenticated", "oversize", *[k for k in DECODE_KINDS if k != "oversize"], "replayed", "out_of_order")
STAT_KEYS = ("received", "accepted", *[f"dropped_{k}" for k in DROP_KINDS], "errors", "resyncs", "inbox_overflow")


def is_loopback(host: str) -> bool:
    """True for ``localhost`` and loopback IP literals; every other host (``0.0.0.0``, ``""``) is exposed."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@dataclass
class _Track:
    """The stream state a datagram is checked against (see the module docstring)."""

    seq: int
    t: float
    arrival: float
    offset: float  # min(arrival - t), creeping by OFFSET_DRIFT

    @classmethod
    def start(cls, seq: int, t: float, arrival: float) -> _Track:
        return cls(seq, t, arrival, arrival - t)

    def misfit(self, seq: int, t: float, arrival: float) -> str | None:
        """None when the datagram fits, else the drop kind."""
        elapsed = max(0.0, arrival - self.arrival)
        lead = t + self.offset + OFFSET_DRIFT * elapsed - arrival
        if not -MAX_LATENCY_S <= lead <= MAX_LEAD_S:
            return "implausible_time"
        if abs(seq - self.seq) > MAX_SEQ_RATE * (elapsed + 1.0):
            return "implausible_seq"
        if seq <= self.seq or t <= self.t:
            return "out_of_order"
        return None

    def advance(self, seq: int, t: float, arrival: float) -> None:
        elapsed = max(0.0, arrival - self.arrival)
        self.offset = min(self.offset + OFFSET_DRIFT * elapsed, arrival - t)
        self.seq, self.t, self.arrival = seq, t, arrival


class PoseStreamSource(Source):
    name = "pose_stream"
    kind = "poses"
    live = True
    foreign_clock = True

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 5005,
        rate_hz: float = 30.0,
        secret: bytes | None = None,
        max_datagram: int = 8192,
        base_from_sender: np.ndarray | None = None,
        workspace_radius_m: float | None = None,
        workspace_margin_m: float = WORKSPACE_MARGIN_M,
        robot: str | None = None,
    ) -> None:
        """``workspace_radius_m``: largest distance of a TCP target from its arm's base [m]; None: the robot's
        reach + ``workspace_margin_m``. ``robot``: the robot name or parameter file the reach comes from; None:
        the known robot whose action layout the pipeline reports at ``open``."""
        super().__init__()
        if not is_loopback(host) and secret is None:
            raise SourceConfigError(
                f"pose_stream: binding {host!r} exposes the robot to the network; it requires a shared secret "
                "(set the UTTG_POSE_SECRET environment variable or --source.secret_file) and HMAC-signed "
                "datagrams (scripts/send_pose_stream.py --secret-file ...)"
            )
        if secret is not None and len(secret) < MIN_SECRET_BYTES:
            raise SourceConfigError(f"pose_stream: the shared secret must be at least {MIN_SECRET_BYTES} bytes")
        if not 0 <= port <= 65535 or not rate_hz > 0:
            raise SourceConfigError(f"pose_stream: bad port {port} or rate {rate_hz}")
        if not 1 <= max_datagram <= MAX_BODY_BYTES:
            raise SourceConfigError(
                f"pose_stream: --source.max_datagram must be 1..{MAX_BODY_BYTES} bytes, got {max_datagram}"
            )
        if workspace_radius_m is not None and not 0 < workspace_radius_m < float("inf"):
            raise SourceConfigError(
                f"pose_stream: --source.workspace_radius_m must be a positive distance in "
                f"metres (or unset for the robot's reach), got {workspace_radius_m}"
            )
        if not 0 <= workspace_margin_m < float("inf"):
            raise SourceConfigError(
                f"pose_stream: --source.workspace_margin_m must be >= 0 m, got {workspace_margin_m}"
            )
        self.host, self.port, self.rate_hz = host, int(port), float(rate_hz)
        self.secret = secret
        self.max_datagram = int(max_datagram)
        self.base_from_sender = np.eye(4) if base_from_sender is None else np.asarray(base_from_sender, dtype=float)
        self.workspace_radius_m, self.workspace_margin_m = workspace_radius_m, float(workspace_margin_m)
        self.robot = robot
        self.workspace: Workspace | None = None  # in the robot base frame, set by open()
        self._sender_workspace: Workspace | None = None  # the same in the sender's frame (what decode checks)
        self._inbox = SampleInbox(maxlen=INBOX_SIZE)
        self._running = False
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._seen: deque[int] = deque(maxlen=REPLAY_WINDOW)
        self._seen_set: set[int] = set()
        self._track: _Track | None = None
        self._run: _Track | None = None  # candidate track of datagrams that do not fit the current one
        self._run_length = 0
        self._high_water: int | None = None  # largest seq ever accepted
        self._rebase = 0.0  # added to the current track's stamps
        self._last_out: tuple[float, float] | None = None  # (handed-on stamp, arrival) of the last sample
        self.stats = {key: 0 for key in STAT_KEYS}

    @property
    def nominal_rate(self) -> float:
        return self.rate_hz

    @property
    def address(self) -> tuple[str, int]:
        """The bound address (the real port when 0 was asked for)."""
        assert self._sock is not None, "open() first"
        return self._sock.getsockname()[:2]

    def open(self, context: SourceContext) -> None:
        super().open(context)
        self._num_poses, self._num_grippers = context.num_end_effectors, context.num_grippers
        self.workspace = self._workspace(context)
        self._sender_workspace = self.workspace.transformed(np.linalg.inv(self.base_from_sender))
        family = socket.AF_INET6 if ":" in self.host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            sock.bind((self.host, self.port))
        except OSError as err:
            sock.close()
            raise SourceStartError(
                f"pose_stream: cannot bind UDP {self.host}:{self.port} ({err}); is another "
                "receiver running, or choose --source.port"
            ) from err
        sock.settimeout(0.1)
        self._kernel_stamps = False
        if sys.platform.startswith("linux"):  # arrival = when the datagram came, not when this thread got the GIL
            try:
                sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
                self._kernel_stamps = True
            except OSError:
                pass
        self._sock = sock
        self._running = True
        self._thread = threading.Thread(target=self._receive_loop, name="uttg-pose-stream", daemon=True)
        self._thread.start()
        logger.info(
            "pose_stream: listening on udp://%s:%d (%s)",
            *self.address,
            "HMAC-SHA256 required" if self.secret else "loopback, unauthenticated",
        )

    def _workspace(self, context: SourceContext) -> Workspace:
        """Per end effector: a sphere around its arm's base (robot base frame), see the constructor."""
        from uttg_collect.kinematics.workspace import reaches_for

        try:
            reaches = reaches_for(self.robot, context.action_names, context.num_end_effectors)
        except ValueError as err:  # RobotConfigError, a robot with other end effectors
            raise SourceConfigError(f"pose_stream: cannot bound the workspace by robot {self.robot!r}: {err}") from err
        if reaches is None:
            radius = self.workspace_radius_m if self.workspace_radius_m is not None else float("inf")
            logger.warning(
                "pose_stream: no robot parameter file matches the action layout, so TCP targets are "
                "checked only against %s m of the base origin; pass the robot to bound them by its reach",
                radius,
            )
            return Workspace(np.zeros((context.num_end_effectors, 3)), np.full(context.num_end_effectors, radius))
        centers = np.stack([r.center for r in reaches])
        if self.workspace_radius_m is not None:
            radii: np.ndarray = np.full(len(reaches), self.workspace_radius_m)
        else:
            radii = np.array([r.reach for r in reaches]) + self.workspace_margin_m
        logger.info(
            "pose_stream: TCP targets farther than %s m from their arm's base are rejected", np.round(radii, 3).tolist()
        )
        return Workspace(centers, radii)

    def _receive_loop(self) -> None:
        assert self._sock is not None
        ancillary = socket.CMSG_SPACE(16) if self._kernel_stamps else 0
        while self._running:
            try:
                data, cmsgs, _, _ = self._sock.recvmsg(self.max_datagram + 1, ancillary)
            except TimeoutError:
                continue
            except OSError as err:
                if self._running:
                    self._failure = f"pose_stream socket {self.host}:{self.port} failed: {err}"
                    logger.error(self._failure)
                return
            try:
                self.handle(data, self._arrival(cmsgs))
            except Exception:  # a sender must never be able to kill the receiver
                self.count("errors")
                logger.warning("pose_stream: datagram handling failed (counted in 'errors')", exc_info=True)

    def _arrival(self, cmsgs: list) -> float:
        """Pipeline time of the datagram's arrival in the kernel: a receiver thread starved of the GIL for a while
        (an episode reset) must not see the queued datagrams as late, nor the wait as a silent sender."""
        now = self.context.now()
        for level, kind, payload in cmsgs:
            if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS and len(payload) >= 16:
                sec, nsec = struct.unpack("qq", payload[:16])
                age = time.time() - (sec + nsec * 1e-9)
                if 0.0 <= age <= MAX_KERNEL_AGE_S:
                    return now - age
        return now

    def _drop(self, kind: str, detail: object = None) -> None:
        key = f"dropped_{kind}"
        self.count(key)
        if self.stats[key] <= 3:
            logger.warning("pose_stream: dropped a datagram (%s)%s", kind, f": {detail}" if detail else "")

    def handle(self, data: bytes, arrival: float) -> None:
        """Process one datagram as if it arrived at pipeline time ``arrival`` (the receive thread calls this)."""
        self.count("received")
        if len(data) > self.max_datagram:
            self._drop("oversize", f"{len(data)} bytes > --source.max_datagram {self.max_datagram}")
            return
        body, mac = split_mac(data)
        if self.secret is not None and not verify(body, mac, self.secret):
            self._drop("unauthenticated")
            return
        try:
            msg = decode(body, self._num_poses, self._num_grippers, self._sender_workspace)
        except DatagramError as err:
            self._drop(err.kind, err)
            return
        self._sequence(msg.seq, msg.t, arrival, msg.poses, msg.gripper)

    def _sequence(self, seq: int, t: float, arrival: float, poses: np.ndarray, gripper: np.ndarray | None) -> None:
        """Accept, drop or re-synchronize (module docstring)."""
        track = self._track
        if track is None:
            self._start_track(_Track.start(seq, t, arrival), seq, t, arrival, poses, gripper, resync=False)
            return
        misfit = "replayed" if seq in self._seen_set else track.misfit(seq, t, arrival)
        if misfit is None:
            track.advance(seq, t, arrival)
            self._run, self._run_length = None, 0
            self._accept(seq, t, arrival, poses, gripper)
            return
        may_restart = self.secret is None or (self._high_water is not None and seq > self._high_water)
        if may_restart and arrival - track.arrival > RESYNC_GAP_S:
            self._start_track(_Track.start(seq, t, arrival), seq, t, arrival, poses, gripper, resync=True)
            return
        if may_restart:
            run = self._run
            if run is not None and run.misfit(seq, t, arrival) is None:
                run.advance(seq, t, arrival)
                self._run_length += 1
            else:
                run = _Track.start(seq, t, arrival)
                self._run, self._run_length = run, 1
            if self._run_length >= RESYNC_COUNT:
                self._start_track(run, seq, t, arrival, poses, gripper, resync=True)
                return
        self._drop(misfit, f"seq {seq}, t {t:.6g} s against the stream's seq {track.seq}, t {track.t:.6g} s")

    def _start_track(
        self,
        track: _Track,
        seq: int,
        t: float,
        arrival: float,
        poses: np.ndarray,
        gripper: np.ndarray | None,
        resync: bool,
    ) -> None:
        if resync and self._last_out is not None:
            last_stamp, last_arrival = self._last_out
            self._rebase = last_stamp + max(arrival - last_arrival, 1e-6) - t
            self.count("resyncs")
            logger.warning(
                "pose_stream: re-synchronized to the sender (seq %d, t %.6g s); %d re-synchronization(s) so far",
                seq,
                t,
                self.stats["resyncs"],
            )
        if self._high_water is not None and seq <= self._high_water:  # restarted counter: old seqs come again
            self._seen.clear()
            self._seen_set.clear()
        self._track, self._run, self._run_length = track, None, 0
        self._accept(seq, t, arrival, poses, gripper)

    def _accept(self, seq: int, t: float, arrival: float, poses: np.ndarray, gripper: np.ndarray | None) -> None:
        if len(self._seen) == self._seen.maxlen:
            self._seen_set.discard(self._seen[0])
        self._seen.append(seq)
        self._seen_set.add(seq)
        self._high_water = seq if self._high_water is None else max(self._high_water, seq)
        stamp = t + self._rebase
        self._last_out = (stamp, arrival)
        if self._inbox.put(
            Sample(t=stamp, t_arrival=arrival, poses=self.base_from_sender @ poses, gripper=gripper, seq=seq)
        ):
            self.count("inbox_overflow")
        self.count("accepted")

    def start_episode(self, episode: EpisodeContext) -> None:
        self.poll(0.0)  # drop what arrived between episodes

    def poll(self, now: float) -> list[Sample]:
        return self._inbox.drain()

    def wait(self, timeout: float) -> None:
        self._inbox.wait(timeout)

    def close(self) -> None:
        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def describe(self) -> dict:
        info = super().describe()
        info.update(host=self.host, port=self.port, authenticated=self.secret is not None)
        if self.workspace is not None:
            info["workspace_radius_m"] = [round(float(r), 4) for r in self.workspace.radii]
        return info
