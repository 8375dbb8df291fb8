"""The leader source: any LeRobot ``Teleoperator`` (so101_leader, koch_leader, bi_so_leader, a plugin...),
configured exactly as in LeRobot, polled at its own rate on its own thread.

Each reading (``get_action()``, a flat dict) is stamped on the pipeline clock at the middle of the read and
mapped by a :class:`~uttg_collect.sources.joint_map.JointMapper` (joint samples) or
:class:`~uttg_collect.sources.joint_map.FkMapper` (pose samples for the follower's IK). Connection failures
name the device type and port; a device that stops answering mid-episode (``max_errors`` reads in a row) marks
the source failed, and the pipeline brings the robot to rest and ends the episode with that reason.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from typing import Any

from uttg_collect.sources.base import EpisodeContext, Sample, Source, SourceConfigError, SourceContext, SourceStartError
from uttg_collect.sources.inbox import SampleInbox
from uttg_collect.sources.joint_map import FkMapper, JointMapper

logger = logging.getLogger(__name__)


def _describe_device(config: Any) -> str:
    port = getattr(config, "port", None) or getattr(config, "left_arm_port", None)
    kind = getattr(config, "type", type(config).__name__)
    return f"{kind} on {port}" if port else str(kind)


class LeaderSource(Source):
    name = "leader"
    live = True

    def __init__(
        self,
        mapper: JointMapper | FkMapper,
        teleop_config: Any | None = None,
        teleop: Any | None = None,
        rate_hz: float = 50.0,
        calibrate: bool = False,
        max_errors: int = 10,
    ) -> None:
        super().__init__()
        if teleop is None and teleop_config is None:
            raise SourceConfigError("leader: give a teleoperator config (--source.teleop.type=... as in LeRobot)")
        if not 1.0 <= rate_hz <= 1000.0:
            raise SourceConfigError(f"leader rate_hz must be in 1..1000 Hz, got {rate_hz}")
        self.mapper = mapper
        self.kind = "poses" if isinstance(mapper, FkMapper) else "joints"
        self.teleop_config = teleop_config
        self.teleop = teleop
        self.rate_hz = float(rate_hz)
        self.calibrate = calibrate
        self.max_errors = max_errors
        self._inbox = SampleInbox()
        self._running = False
        self._thread: threading.Thread | None = None
        self._seq = 0
        self.stats = {"readings": 0, "read_errors": 0, "map_errors": 0}

    @property
    def nominal_rate(self) -> float:
        return self.rate_hz

    @property
    def device(self) -> str:
        return _describe_device(self.teleop_config if self.teleop_config is not None else self.teleop)

    def open(self, context: SourceContext) -> None:
        super().open(context)
        if self.teleop is None:
            from lerobot.teleoperators import make_teleoperator_from_config

            try:
                self.teleop = make_teleoperator_from_config(self.teleop_config)
            except Exception as err:  # LeRobot raises ValueError/ImportError/device errors
                raise SourceStartError(f"leader: cannot create teleoperator {self.device}: {err}") from err
        try:
            if not getattr(self.teleop, "is_connected", False):
                self.teleop.connect(calibrate=self.calibrate)
            first = self.teleop.get_action()
        except Exception as err:
            raise SourceStartError(f"leader: cannot connect to {self.device}: {type(err).__name__}: {err}") from err
        checker = self.mapper.joints if isinstance(self.mapper, FkMapper) else self.mapper
        checker.check(first)
        self._running = True
        self._thread = threading.Thread(target=self._poll_loop, name="uttg-leader", daemon=True)
        self._thread.start()
        logger.info("leader: polling %s at %.0f Hz", self.device, self.rate_hz)

    def _poll_loop(self) -> None:
        period = 1.0 / self.rate_hz
        next_time = time.perf_counter()
        errors = 0
        teleop = self.teleop
        assert teleop is not None, "start() creates the teleoperator before polling"
        while self._running:
            before = self.context.now()
            try:
                reading = teleop.get_action()
            except Exception as err:  # noqa: BLE001 - any device error counts; too many in a row is fatal
                errors += 1
                self.count("read_errors")
                if errors >= self.max_errors:
                    self._failure = f"leader {self.device} stopped answering ({type(err).__name__}: {err})"
                    logger.error(self._failure)
                    self._inbox.wake()
                    return
            else:
                errors = 0
                after = self.context.now()
                self._emit(reading, 0.5 * (before + after), after)
            next_time += period
            delay = next_time - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            else:
                next_time = time.perf_counter()

    def _emit(self, reading: dict, stamp: float, arrival: float) -> None:
        self.count("readings")
        try:
            if isinstance(self.mapper, FkMapper):
                poses, gripper = self.mapper.map(reading)
                sample = Sample(t=stamp, t_arrival=arrival, poses=poses, gripper=gripper, seq=self._seq)
            else:
                sample = Sample(t=stamp, t_arrival=arrival, q=self.mapper.map(reading), seq=self._seq)
        except (KeyError, ValueError, TypeError) as err:
            self.count("map_errors")
            if self.stats["map_errors"] <= 3:
                logger.warning("leader: reading not usable (%s)", err)
            return
        self._seq += 1
        self._inbox.put(sample)

    def start_episode(self, episode: EpisodeContext) -> None:
        if isinstance(self.mapper, FkMapper):
            self.mapper.start(episode.scene.tcp_poses())
        self.discard_pending()  # drop (and count) readings taken between episodes

    def poll(self, now: float) -> list[Sample]:
        return self._inbox.drain()

    def wait(self, timeout: float) -> None:
        self._inbox.wait(timeout)

    def close(self) -> None:
        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
        if self.teleop is not None and getattr(self.teleop, "is_connected", False):
            with contextlib.suppress(Exception):
                self.teleop.disconnect()

    def describe(self) -> dict:
        info = super().describe()
        info.update(device=self.device, mapping="fk" if isinstance(self.mapper, FkMapper) else "joints")
        return info
