"""The page and its WebSocket on one port, served from a thread with its own asyncio loop (``websockets``).

``GET /?token=T`` is the page, ``GET /app.js`` etc. its scripts (public: they hold no secret), and
``/ws?token=T`` the WebSocket. A request for the page or the socket without the right token is refused with
403 and counted (``refused_token``); a second controller while one is connected is refused with 409 and
counted (``refused_busy``) unless takeover is allowed, in which case the old one is closed (``takeovers``).

Per connection the server runs the clock handshake (:mod:`clock_sync`): a burst of pings at connect, then
one every :data:`PING_INTERVAL_S`. Every text message goes through :func:`codec.decode`; whatever it
refuses is counted by kind and the connection goes on. Nothing a client sends can stop the server: a handler
exception is counted in ``errors``.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import ssl
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from http import HTTPStatus
from importlib import resources
from urllib.parse import parse_qs, urlsplit

from websockets.asyncio.server import Server, ServerConnection, serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from uttg_collect.sources.base import SourceStartError
from uttg_collect.sources.webxr.clock_sync import ClockSync
from uttg_collect.sources.webxr.codec import MAX_MESSAGE_BYTES, MessageError, PongMessage, PoseMessage, decode
from uttg_collect.sources.webxr.security import check_token

logger = logging.getLogger(__name__)

#: pings sent right after a connection opens, and their spacing [s]: a usable offset within ~0.2 s
PING_BURST, PING_BURST_GAP_S = 8, 0.02
PING_INTERVAL_S = 0.25
#: pings whose pong has not come back are forgotten beyond this many
MAX_OUTSTANDING = 32
#: a frame beyond this closes the connection (websockets' own limit); frames below it but above the codec's
#: limit are dropped and counted, the connection stays
HARD_MAX_FRAME = 1 << 16
ASSETS = {"/": ("index.html", "text/html"), "/app.js": ("app.js", "text/javascript"),
          "/xr.js": ("xr.js", "text/javascript")}  # fmt: skip

PoseHandler = Callable[[PoseMessage, float, ClockSync], None]


def asset(name: str) -> bytes:
    return resources.files("uttg_collect.sources.webxr.assets").joinpath(name).read_bytes()


@dataclass
class _Peer:
    """One controller connection: its clock estimate and unanswered pings."""

    ws: ServerConnection
    sync: ClockSync = field(default_factory=ClockSync)
    pings: dict[int, float] = field(default_factory=dict)
    next_id: int = 0


class PageServer:
    def __init__(
        self,
        host: str,
        port: int,
        token: str,
        on_pose: PoseHandler,
        count: Callable[[str], None],
        ssl_context: ssl.SSLContext | None = None,
        allow_takeover: bool = False,
        max_message: int = MAX_MESSAGE_BYTES,
        on_hello: Callable[[str, str], None] | None = None,
        ping_interval_s: float = PING_INTERVAL_S,
    ) -> None:
        self.host, self.port, self.token = host, port, token
        self.on_pose, self.count, self.on_hello = on_pose, count, on_hello
        self.ssl_context, self.allow_takeover, self.max_message = ssl_context, allow_takeover, max_message
        self.ping_interval_s = ping_interval_s
        self.peer: _Peer | None = None
        self.connections = 0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._server: Server | None = None
        self._thread: threading.Thread | None = None
        self._stopped: asyncio.Event | None = None

    # ---- life cycle ----------------------------------------------------------------------------------------
    def start(self) -> int:
        """Bind and serve; returns the bound port. Raises :class:`SourceStartError` naming the address."""
        ready: threading.Event = threading.Event()
        failure: list[BaseException] = []
        self._thread = threading.Thread(target=self._run, args=(ready, failure), name="uttg-webxr", daemon=True)
        self._thread.start()
        ready.wait(10.0)
        if failure or self._server is None:
            err = failure[0] if failure else TimeoutError("the server thread did not start")
            raise SourceStartError(
                f"webxr: cannot serve on {self.host}:{self.port} ({err}); is another uttg-record running, "
                "or choose --source.port"
            ) from err
        self.port = int(next(iter(self._server.sockets)).getsockname()[1])
        return self.port

    def _run(self, ready: threading.Event, failure: list[BaseException]) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        try:
            loop.run_until_complete(self._serve(ready))
        except BaseException as err:  # noqa: BLE001 - handed to start(), which raises SourceStartError
            failure.append(err)
            ready.set()
        finally:
            loop.close()

    async def _serve(self, ready: threading.Event) -> None:
        self._stopped = asyncio.Event()
        async with serve(
            self._handle,
            self.host,
            self.port,
            ssl=self.ssl_context,
            process_request=self._process_request,
            max_size=HARD_MAX_FRAME,
            compression=None,  # no decompression bombs, no per-message deflate CPU
            ping_interval=5.0,
            ping_timeout=10.0,
        ) as server:
            self._server = server
            ready.set()
            await self._stopped.wait()

    def stop(self) -> None:
        loop, stopped = self._loop, self._stopped
        if loop is not None and stopped is not None and not loop.is_closed():
            with contextlib.suppress(RuntimeError):  # the loop ended meanwhile
                loop.call_soon_threadsafe(stopped.set)
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        self._server = None

    # ---- HTTP: page, scripts, token and busy checks --------------------------------------------------------
    def _process_request(self, connection: ServerConnection, request: Request) -> Response | None:
        url = urlsplit(request.path)
        token = parse_qs(url.query).get("token", [None])[0]
        if url.path == "/ws":
            if not check_token(token, self.token):
                self.count("refused_token")
                return connection.respond(HTTPStatus.FORBIDDEN, "wrong or missing access token\n")
            if self.peer is not None and not self.allow_takeover:
                self.count("refused_busy")
                return connection.respond(
                    HTTPStatus.CONFLICT, "another controller is connected (start with --source.allow_takeover)\n"
                )
            return None
        if url.path == "/favicon.ico":
            return Response(204, "No Content", Headers([("Content-Length", "0")]), b"")
        if url.path not in ASSETS:
            return connection.respond(HTTPStatus.NOT_FOUND, "not found\n")
        if url.path == "/" and not check_token(token, self.token):
            self.count("refused_token")
            return connection.respond(
                HTTPStatus.FORBIDDEN, "wrong or missing access token: open the URL uttg-record printed\n"
            )
        name, mime = ASSETS[url.path]
        body = asset(name)
        headers = Headers(
            [
                ("Content-Type", f"{mime}; charset=utf-8"),
                ("Content-Length", str(len(body))),
                ("Cache-Control", "no-store"),
                ("X-Content-Type-Options", "nosniff"),
                ("Referrer-Policy", "no-referrer"),  # the token must not leak to other sites
            ]
        )
        return Response(200, "OK", headers, body)

    # ---- WebSocket -----------------------------------------------------------------------------------------
    async def _handle(self, ws: ServerConnection) -> None:
        old = self.peer
        if old is not None:
            if not self.allow_takeover:  # raced another handshake past _process_request
                self.count("refused_busy")
                await ws.close(4009, "another controller is connected")
                return
            self.count("takeovers")
            await old.ws.close(4001, "taken over by another controller")
        peer = _Peer(ws)
        self.peer = peer
        self.connections += 1
        logger.info("webxr: controller connected from %s", ws.remote_address)
        pinger = asyncio.create_task(self._ping(peer))
        try:
            async for message in ws:
                arrival = time.perf_counter()
                try:
                    self._receive(peer, message, arrival)
                except Exception:  # a client must never stop the server
                    self.count("errors")
                    logger.warning("webxr: message handling failed (counted in 'errors')", exc_info=True)
        except ConnectionClosed as closed:
            if closed.rcvd is not None and closed.rcvd.code == 1009 or closed.sent and closed.sent.code == 1009:
                self.count("dropped_oversize")
        finally:
            pinger.cancel()
            if self.peer is peer:
                self.peer = None
            logger.info("webxr: controller disconnected")

    def _receive(self, peer: _Peer, message: str | bytes, arrival: float) -> None:
        self.count("received")
        try:
            msg = decode(message, self.max_message)
        except MessageError as err:
            self.count(f"dropped_{err.kind}")
            return
        if isinstance(msg, PongMessage):
            t0 = peer.pings.pop(msg.id, None)
            if t0 is None or not peer.sync.add(t0, msg.t1, msg.t2, arrival):
                self.count("dropped_bad_pong")
            else:
                self.count("pongs")
            return
        if isinstance(msg, PoseMessage):
            self.on_pose(msg, arrival, peer.sync)
            return
        self.count("hellos")
        if self.on_hello is not None:
            self.on_hello(msg.device, msg.user_agent)

    async def _ping(self, peer: _Peer) -> None:
        with contextlib.suppress(ConnectionClosed):
            for k in range(10**12):
                peer.next_id += 1
                if len(peer.pings) >= MAX_OUTSTANDING:
                    peer.pings.pop(next(iter(peer.pings)))
                t0 = time.perf_counter()
                peer.pings[peer.next_id] = t0
                status = (
                    {"offset_ms": peer.sync.offset * 1e3, "rtt_ms": peer.sync.best().rtt * 1e3}
                    if peer.sync.ready
                    else {}
                )
                await peer.ws.send(json.dumps({"type": "ping", "id": peer.next_id, **status}))
                await asyncio.sleep(PING_BURST_GAP_S if k < PING_BURST else self.ping_interval_s)
