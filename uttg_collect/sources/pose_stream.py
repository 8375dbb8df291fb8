"""The pose-stream source: hand/wrist poses from a headset or tracker as UDP datagrams (:mod:`pose_codec`).

Safety by default: it binds 127.0.0.1. Binding any other address requires a shared secret (at least 16
bytes), and then every datagram must carry a valid HMAC-SHA256. Unauthenticated, malformed, oversized,
replayed (``seq`` already seen) and out-of-order (older ``seq`` or ``t``) datagrams are dropped and counted in
``stats``; nothing a sender does can crash the receiver thread. Stamps are the sender's clock; the pipeline
maps them onto its own (``foreign_clock``).
"""

from __future__ import annotations

import ipaddress
import logging
import socket
import threading
from collections import deque

import numpy as np

from uttg_collect.sources.base import EpisodeContext, Sample, Source, SourceConfigError, SourceContext, SourceStartError
from uttg_collect.sources.inbox import SampleInbox
from uttg_collect.sources.pose_codec import DatagramError, decode, split_mac, verify

logger = logging.getLogger(__name__)

MIN_SECRET_BYTES = 16
REPLAY_WINDOW = 4096


def is_loopback(host: str) -> bool:
    """True for ``localhost`` and loopback IP literals; every other host (``0.0.0.0``, ``""``) is exposed."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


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
    ) -> None:
        super().__init__()
        if not is_loopback(host) and secret is None:
            raise SourceConfigError(
                f"pose_stream: binding {host!r} exposes the robot to the network; it requires a shared secret "
                "(set the UTTG_POSE_SECRET environment variable or --source.secret_file) and HMAC-signed "
                "datagrams (scripts/send_pose_stream.py --secret-file ...)"
            )
        if secret is not None and len(secret) < MIN_SECRET_BYTES:
            raise SourceConfigError(f"pose_stream: the shared secret must be at least {MIN_SECRET_BYTES} bytes")
        if not 0 <= port <= 65535 or rate_hz <= 0:
            raise SourceConfigError(f"pose_stream: bad port {port} or rate {rate_hz}")
        self.host, self.port, self.rate_hz = host, int(port), float(rate_hz)
        self.secret = secret
        self.max_datagram = int(max_datagram)
        self.base_from_sender = np.eye(4) if base_from_sender is None else np.asarray(base_from_sender, dtype=float)
        self._inbox = SampleInbox()
        self._running = False
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._seen: deque[int] = deque(maxlen=REPLAY_WINDOW)
        self._seen_set: set[int] = set()
        self._last_seq: int | None = None
        self._last_t: float | None = None
        self.stats = {key: 0 for key in ("received", "accepted", "dropped_unauthenticated", "dropped_malformed",
                                         "dropped_oversize", "dropped_replayed", "dropped_out_of_order", "errors")}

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
        family = socket.AF_INET6 if ":" in self.host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            sock.bind((self.host, self.port))
        except OSError as err:
            sock.close()
            raise SourceStartError(f"pose_stream: cannot bind UDP {self.host}:{self.port} ({err}); is another "
                                   "receiver running, or choose --source.port") from err
        sock.settimeout(0.1)
        self._sock = sock
        self._running = True
        self._thread = threading.Thread(target=self._receive_loop, name="uttg-pose-stream", daemon=True)
        self._thread.start()
        logger.info("pose_stream: listening on udp://%s:%d (%s)", *self.address,
                    "HMAC-SHA256 required" if self.secret else "loopback, unauthenticated")

    def _receive_loop(self) -> None:
        assert self._sock is not None
        while self._running:
            try:
                data = self._sock.recv(self.max_datagram + 1)
            except TimeoutError:
                continue
            except OSError as err:
                if self._running:
                    self._failure = f"pose_stream socket {self.host}:{self.port} failed: {err}"
                    logger.error(self._failure)
                return
            try:
                self._handle(data, self.context.now())
            except Exception:  # noqa: BLE001 - a sender must never be able to kill the receiver
                self.count("errors")
                logger.debug("pose_stream: datagram handling failed", exc_info=True)

    def _handle(self, data: bytes, arrival: float) -> None:
        self.count("received")
        if len(data) > self.max_datagram:
            self.count("dropped_oversize")
            return
        body, mac = split_mac(data)
        if self.secret is not None and not verify(body, mac, self.secret):
            self.count("dropped_unauthenticated")
            return
        try:
            msg = decode(body, self._num_poses, self._num_grippers)
        except DatagramError as err:
            self.count(f"dropped_{err.kind}")
            if self.stats[f"dropped_{err.kind}"] <= 3:
                logger.warning("pose_stream: dropped a datagram: %s", err)
            return
        if msg.seq in self._seen_set:
            self.count("dropped_replayed")
            return
        if (self._last_seq is not None and msg.seq < self._last_seq) or (
            self._last_t is not None and msg.t <= self._last_t
        ):
            self.count("dropped_out_of_order")
            return
        if len(self._seen) == self._seen.maxlen:
            self._seen_set.discard(self._seen[0])
        self._seen.append(msg.seq)
        self._seen_set.add(msg.seq)
        self._last_seq, self._last_t = msg.seq, msg.t
        poses = self.base_from_sender @ msg.poses
        self._inbox.put(Sample(t=msg.t, t_arrival=arrival, poses=poses, gripper=msg.gripper, seq=msg.seq))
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
        return info
