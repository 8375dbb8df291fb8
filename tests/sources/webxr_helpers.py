"""Helpers of the WebXR tests: a source on a free port with ALOHA's layout, a scene at home, a Python device
that speaks the page's protocol (real WebSocket client, its own clock), and a TCP proxy that delays each
direction by its own jittery amount (a Wi-Fi link, asymmetric)."""

from __future__ import annotations

import asyncio
import contextlib
import json
import threading
import time
from collections.abc import Callable

import numpy as np
from websockets.asyncio.client import ClientConnection, connect

from uttg_collect.kinematics import load_robot
from uttg_collect.kinematics.fk import ForwardKinematics
from uttg_collect.sources.base import EpisodeContext, SourceContext
from uttg_collect.sources.webxr.source import WebXRSource

ROBOT = load_robot("aloha")
HOME = ROBOT.home_action
HOME_TCP = ForwardKinematics(ROBOT).from_action(HOME)  # (2, 4, 4)


class HomeScene:
    """The scene at ALOHA's home: what the source reads at ``start_episode``."""

    time = 0.0

    def object_state(self) -> np.ndarray:
        return np.zeros(0)

    def measured_action(self) -> np.ndarray:
        return HOME.copy()

    def tcp_poses(self) -> np.ndarray:
        return HOME_TCP.copy()


def context(now: Callable[[], float] = time.perf_counter) -> SourceContext:
    return SourceContext(tuple(ROBOT.action_names), HOME, 2, tuple(ROBOT.gripper_indices), now=now)


def open_source(**kwargs) -> WebXRSource:
    kwargs.setdefault("show_qr", False)
    source = WebXRSource(port=kwargs.pop("port", 0), robot="aloha", **kwargs)
    source.open(context())
    source.start_episode(EpisodeContext(0, 0, HomeScene()))
    return source


def pose_message(seq: int, t_ms: float, inputs: list[dict], device: str = "test") -> str:
    return json.dumps({"type": "pose", "seq": seq, "t": t_ms, "device": device, "inputs": inputs})


def hand(name: str, p=(0.0, 1.2, -0.3), q=(0.0, 0.0, 0.0, 1.0), clutch=True, **extra) -> dict:
    return {"hand": name, "p": list(p), "q": list(q), "clutch": clutch, **extra}


class Device:
    """The page's protocol from Python: answers pings on its own clock (``perf_counter`` + ``offset_s``, in
    ms as ``performance.now()``), sends what it is told. Runs its own asyncio loop on a thread."""

    def __init__(self, url: str, offset_s: float = 0.0) -> None:
        self.url, self.offset_s = url, offset_s
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self.thread.start()
        self.ws: ClientConnection | None = None
        self.pings: list[dict] = []
        self._reader: asyncio.Future | None = None

    def now_ms(self) -> float:
        return 1e3 * (time.perf_counter() + self.offset_s)

    def run(self, coro, timeout: float = 30.0):
        return asyncio.run_coroutine_threadsafe(coro, self.loop).result(timeout)

    def connect(self) -> None:
        async def go() -> None:
            self.ws = await connect(self.url, max_size=None, compression=None, open_timeout=5)
            self._reader = asyncio.ensure_future(self._read())

        self.run(go())

    async def _read(self) -> None:
        assert self.ws is not None
        with contextlib.suppress(Exception):
            async for raw in self.ws:
                t1 = self.now_ms()
                msg = json.loads(raw)
                if msg.get("type") == "ping":
                    self.pings.append(msg)
                    await self.ws.send(json.dumps({"type": "pong", "id": msg["id"], "t1": t1, "t2": self.now_ms()}))

    def send(self, data: str | bytes) -> None:
        assert self.ws is not None
        self.run(self.ws.send(data))

    def close(self) -> None:
        if self.ws is not None:
            with contextlib.suppress(Exception):
                self.run(self.ws.close(), timeout=5)
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(timeout=5)


def wait_until(predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.002)
    return True


class DelayProxy:
    """TCP proxy on 127.0.0.1: bytes from the client reach the server ``up()`` s later, bytes back ``down()`` s
    later (each a fresh draw per chunk, kept in order as TCP would)."""

    def __init__(self, target_port: int, up: Callable[[], float], down: Callable[[], float]) -> None:
        self.target_port, self.up, self.down = target_port, up, down
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self.thread.start()
        self.server = asyncio.run_coroutine_threadsafe(
            asyncio.start_server(self._client, "127.0.0.1", 0), self.loop
        ).result(5)
        self.port = self.server.sockets[0].getsockname()[1]

    async def _client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        up_reader, up_writer = await asyncio.open_connection("127.0.0.1", self.target_port)
        await asyncio.gather(self._pipe(reader, up_writer, self.up), self._pipe(up_reader, writer, self.down))

    async def _pipe(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter, delay: Callable[[], float]):
        queue: asyncio.Queue = asyncio.Queue()

        async def deliver() -> None:
            while True:
                due, data = await queue.get()
                await asyncio.sleep(max(0.0, due - self.loop.time()))
                if data is None:
                    writer.close()
                    return
                writer.write(data)
                await writer.drain()

        task = asyncio.ensure_future(deliver())
        last_due = 0.0
        with contextlib.suppress(ConnectionError):
            while data := await reader.read(65536):
                last_due = max(last_due, self.loop.time() + delay())  # in order, as TCP delivers
                queue.put_nowait((last_due, data))
        queue.put_nowait((last_due, None))
        await task

    def close(self) -> None:
        self.server.close()
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(timeout=5)
