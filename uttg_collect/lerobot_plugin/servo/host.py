"""The servo process: it owns the inner robot and sends it the command pipeline's output at ``rate_out``.

Why a process of its own: in LeRobot's process the servo thread waits for the GIL whenever LeRobot's thread
runs Python (a simulated robot's step, a policy's pre-processing, a camera frame's conversion): measured p99
lateness 1.5 ms at 200 Hz with only a sim robot in the loop. Here nothing but the servo holds the GIL for
long: the planner runs in this process's own child (:class:`~uttg_collect.pipeline.planner_process.PlannerProcess`),
LeRobot's loop in the parent, and the parent's calls arrive over a pipe (:mod:`.servo_process`).

Threads here: the wall driver's input and servo threads (:class:`~uttg_collect.pipeline.wall_driver.WallClockDriver`,
built by :func:`~uttg_collect.pipeline.drivers.make_driver`, the same pipeline, watchdog and output guard as
every other entry point) and this process's main thread, which serves the parent's messages. The servo's
writes and the observation reads share one bus lock (LeRobot's ``ThreadSafeRobot`` pattern): a serial bus
takes one transaction at a time, and the servo, sleeping between ticks, never starves an observation.

Safety: a write that raises is logged once, stops the servo (no further write) and sets ``failed``, so the
parent's next ``send_action`` raises with the reason; on ``stop`` (the parent's ``disconnect``) or when the
parent dies, the servo stops before the inner robot disconnects.
"""

from __future__ import annotations

import contextlib
import logging
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from uttg_collect.lerobot_plugin.servo.action_source import ActionSource
from uttg_collect.lerobot_plugin.servo.bus_reads import BusReads
from uttg_collect.lerobot_plugin.servo.image_slots import ImageSlots
from uttg_collect.lerobot_plugin.servo.sim_inner import SimInner
from uttg_collect.lerobot_plugin.servo.watchdog_brake import WatchdogBrake
from uttg_collect.pipeline.clocks import WallClock, responsive_threads
from uttg_collect.pipeline.episode_log import InputCounts
from uttg_collect.pipeline.planner import PlannerSpec
from uttg_collect.trajectory.limits import JointLimits

logger = logging.getLogger(__name__)

#: a servo this many ticks late skips to the current tick (a robot only takes the newest command); a uttg
#: sim robot instead runs every tick (each write is 1/rate_out simulated seconds, and its camera renders
#: hold the servo for a few ms)
MAX_LAG_TICKS = 5
#: lateness of this many most recent writes is kept for ``stats`` (10 min at 200 Hz)
STATS_TICKS = 120_000


@dataclass(frozen=True)
class HostSpec:
    """Everything the servo process needs; picklable (it is spawned)."""

    inner: Any  # the inner robot's RobotConfig
    planner: PlannerSpec
    robot_limits: JointLimits
    #: the inner robot's action key of each model action, in model order
    keys: tuple[str, ...]
    #: inner robot units per SI unit, per action
    scales: tuple[float, ...]
    watchdog_s: float
    lookahead_s: float
    calibrate: bool = True
    realtime: bool = True


class ServoHost:
    """The inner robot, its bus lock and the wall driver (see module docstring)."""

    def __init__(self, spec: HostSpec, inner: Any, failed: Any) -> None:
        from uttg_collect.pipeline.drivers import make_driver
        from uttg_collect.pipeline.input_stage import InputStage
        from uttg_collect.pipeline.planner_process import PlannerProcess
        from uttg_collect.pipeline.wall_driver import WallClockDriver

        self.spec, self.inner, self.failed = spec, inner, failed
        self.bus = threading.Lock()
        self.scales = np.asarray(spec.scales, dtype=float)
        clock = WallClock()
        self.source = ActionSource(spec.planner.rate_in, lambda: clock.epoch)
        self.sim = SimInner.of(inner)
        driver = make_driver(
            clock,
            self.source,
            InputStage(spec.planner.limits.num_joints),
            PlannerProcess(spec.planner, spec.lookahead_s),
            spec.planner.limits,
            spec.robot_limits,
            spec.planner.rate_out,
            spec.watchdog_s,
            max_lag_ticks=None if self.sim is not None else MAX_LAG_TICKS,
            realtime=spec.realtime,
        )
        assert isinstance(driver, WallClockDriver)
        self.driver = driver
        self.brake = WatchdogBrake(spec.planner.limits, spec.robot_limits.lower, spec.robot_limits.upper)
        self.images = ImageSlots.for_features(dict(inner.observation_features))
        self.counts = InputCounts()
        self.error: str | None = None
        self.writes = 0
        self.lateness = np.zeros(STATS_TICKS)
        self.write_s = np.zeros(STATS_TICKS)
        self._exit = contextlib.ExitStack()
        self._reads = BusReads()
        self._announced = False
        self.totals: dict[str, int] = {}

    # ------------------------------------------------------------------ start
    def measured(self) -> np.ndarray | None:
        """The inner robot's joints (SI, model order) from an observation, or None when it does not report
        every commanded key (the command then starts at the first action)."""
        with self.bus:
            obs = self.inner.get_observation()
        values = [obs.get(key) for key in self.spec.keys]
        if any(not isinstance(v, (int, float, np.floating)) for v in values):
            return None
        return np.asarray(values, dtype=float) / self.scales

    def start(self) -> None:
        q0 = self.measured()
        home = np.zeros(self.spec.planner.limits.num_joints) if q0 is None else q0
        self.driver.clock.start()
        self.driver.start_episode(0.0, home, self.counts, None, wait_for_target=q0 is None)
        if self.sim is not None:
            self.sim.follow()
        self.driver.planner.wait_first_ticks()
        self._exit.enter_context(responsive_threads())
        self.driver.start(self.on_tick)
        logger.info(
            "uttg_servo: %s at %g Hz to %s (%s)",
            self.spec.planner.method,
            self.spec.planner.rate_out,
            self.spec.inner.type,
            "from its measured position" if q0 is not None else "starting at the first action",
        )

    # ------------------------------------------------------------------ servo thread
    def on_tick(self, k: int, t: float, q: np.ndarray | None, late: float) -> bool:
        try:
            return self._write(t, q)
        finally:
            self._reads.serve(self._read)  # in the bus's idle time after this tick's write

    def _read(self) -> dict[str, Any]:
        with self.bus:
            return self.inner.get_observation()

    def _write(self, t: float, q: np.ndarray | None) -> bool:
        if q is None:
            return False
        pipeline = self.driver.pipeline
        q, restart = self.brake.update(t, q, pipeline.output.guard.state, pipeline.watchdog.stalled(t))
        if restart is not None:
            self.restart(t, restart, "actions resumed after a watchdog stop")
        action = dict(zip(self.spec.keys, (q * self.scales).tolist(), strict=True))
        clock = self.driver.clock
        with self.bus:
            if self.sim is not None and self.sim.reset_seen():
                # the scene was reset (a new lerobot-record episode): start again from where the robot is
                self.restart(t, self.sim.measured(), "the sim robot's scene was reset")
                self.brake.cancel()
                return False
            begin = clock.now()
            try:
                self.inner.send_action(action)
            except Exception as err:  # noqa: BLE001 - any bus error stops the servo, reported to the parent
                self.fail(f"the inner robot {self.spec.inner.type} failed a write: {type(err).__name__}: {err}")
                return True
            end = clock.now()
        i = self.writes % STATS_TICKS
        self.lateness[i], self.write_s[i] = begin - t, end - begin
        self.writes += 1
        if self.writes % 100 == 0:
            why = self.driver.failure()
            if why and self.error is None:
                self.fail(f"the command pipeline failed ({why}); the command comes to rest on its last plan")
        return False

    def restart(self, t: float, q0: np.ndarray, why: str) -> None:
        """The pipeline starts again one tick from now, from ``q0`` at rest (its counters restart: kept here).

        On a new time base numbered from 0, so the writes stay one tick apart. Ticks the planner process still
        writes for the previous part are never taken for the new part's: ring and plan board entries carry the
        episode generation (before that tag, on the old numbering, the output guard acted on up to 269 ticks).
        """
        part = self.driver.pipeline.counters()
        for key, value in part.items():
            self.totals[key] = self.totals.get(key, 0) + value
        logger.info("uttg_servo: %s: planning from rest (the part before: %s)", why, part)
        self.driver.clock.start()
        self.driver.start_episode(self.driver.dt, q0, self.counts, None)

    def counters(self) -> dict[str, int]:
        """The pipeline's counters over the whole session (all restarts)."""
        part = self.driver.pipeline.counters()
        return {key: self.totals.get(key, 0) + value for key, value in part.items()}

    def fail(self, reason: str) -> None:
        """Logged once; the parent's next ``send_action`` raises with ``reason``."""
        if self.error is None:
            self.error = reason
            logger.error("uttg_servo stopped: %s", reason)
            self.failed.set()

    # ------------------------------------------------------------------ parent's requests
    def observation(self) -> dict[str, Any]:
        """The inner robot's observation, read by the servo thread right after a write (so a read never
        delays a write), or here when the servo has stopped; its images in their shared segments."""
        running = lambda: self.driver.running and self.error is None  # noqa: E731
        return self.images.pack(self._reads.read(self._read, running))

    def announce(self, episode: int) -> None:
        """LeRobot announced episode ``episode`` in the parent: replay the announcement here, where the inner
        robot listens (a uttg sim robot resets its scene), and let the reset happen at once."""
        record = logging.makeLogRecord(
            {"name": "lerobot", "levelno": logging.INFO, "levelname": "INFO", "funcName": "log_say"}
        )
        record.msg = f"Recording episode {episode}"
        with self.bus:
            if self.sim is not None and self._announced:
                self.sim.log_outcome("ended")
            self._announced = True
            logging.getLogger().handle(record)
            if self.sim is not None:
                self.sim.apply_pending()

    def stats(self) -> dict[str, Any]:
        n = min(self.writes, STATS_TICKS)
        order = np.roll(np.arange(STATS_TICKS), -(self.writes % STATS_TICKS))[-n:] if n else np.arange(0)
        return {
            "writes": self.writes,
            "lateness_s": self.lateness[order].copy(),
            "write_s": self.write_s[order].copy(),
            "counters": self.counters(),
            "inputs": dict(self.counts.status),
            "error": self.error,
            "realtime": self.driver.realtime,
            "watchdog_stops": self.brake.stops,
            "epoch": self.driver.clock.epoch,
        }

    # ------------------------------------------------------------------ end
    def shutdown(self) -> dict[str, Any]:
        """The servo stops first, then the planner, then the inner robot disconnects."""
        summary: dict[str, Any] = {}
        try:
            self.driver.stop()
            summary = {k: v for k, v in self.stats().items() if not isinstance(v, np.ndarray)}
            self.driver.pipeline.stop()
        finally:
            self._exit.close()
            try:
                self.driver.planner.close()
            finally:
                with self.bus:
                    if self.sim is not None:
                        self.sim.log_outcome("at disconnect")
                    self.inner.disconnect()
                self.images.close()
        logger.info("uttg_servo closed after %d writes: %s", self.writes, summary)
        return summary


def _answer(conn: Any, fn: Callable[[], Any]) -> None:
    try:
        value = fn()
    except Exception as err:  # noqa: BLE001 - the parent raises it with the robot's message
        conn.send(("error", f"{type(err).__name__}: {err}"))
    else:
        conn.send(("ok", value))


def serve(conn: Any, host: ServoHost) -> None:
    """The parent's messages, in order, until ``stop`` or the parent's end of the pipe."""
    handlers: dict[str, Callable[..., Any]] = {
        "obs": host.observation,
        "snapshot": lambda: host.sim.snapshot() if host.sim is not None else None,
        "stats": host.stats,
        "failure": lambda: host.error,
    }
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            logger.error("uttg_servo: LeRobot's process is gone; stopping the servo and disconnecting the robot")
            host.shutdown()
            return
        kind = msg[0]
        if kind == "act":
            host.source.put(msg[1], msg[2])
        elif kind == "episode":
            host.announce(int(msg[1]))
        elif kind == "stop":
            _answer(conn, host.shutdown)
            return
        else:
            _answer(conn, handlers[kind])


def host_main(conn: Any, spec: HostSpec, failed: Any) -> None:
    """Entry point of the spawned servo process: connect, start, serve; every failure goes to the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches LeRobot, whose disconnect stops us in order
    logging.basicConfig(  # force: an import while unpickling ``spec`` may have configured logging already
        level=logging.INFO, format="%(levelname)s %(asctime)s uttg-servo %(message)s", force=True
    )
    from lerobot.robots.utils import make_robot_from_config

    t0 = time.monotonic()
    host: ServoHost | None = None
    connected = False
    try:
        inner = make_robot_from_config(spec.inner)
        # the planner's process first: spawned before the robot's own threads start (a camera thread importing
        # cv2 changes sys.path for a moment, and a child spawned then cannot import the standard library)
        host = ServoHost(spec, inner, failed)
        try:
            inner.connect(calibrate=spec.calibrate)
        except EOFError as err:
            raise EOFError(
                f"{err} (it asked for input: calibrate it first with lerobot-calibrate --robot.type={spec.inner.type})"
            ) from err
        connected = True
        host.start()
    except Exception as err:  # noqa: BLE001 - reported to the parent's connect()
        with contextlib.suppress(Exception):
            if host is not None:
                host.driver.stop()
                host.driver.planner.close()
                host.images.close()
            if connected:
                inner.disconnect()
        what = "start the servo" if connected else f"connect the inner robot {spec.inner.type}"
        conn.send(("error", f"cannot {what}: {type(err).__name__}: {err}"))
        return
    conn.send(
        ("ready", {"epoch": host.driver.clock.epoch, "start_s": time.monotonic() - t0, "images": host.images.layout})
    )
    serve(conn, host)
