"""Hostile-datagram soak (issue 17): garbage, oversize, NaN, overflow magnitudes, huge ``seq``/``t``, replays
and valid samples over real UDP to a live pose-stream receiver.

Every datagram sent has one outcome known in advance (accepted, or the ``dropped_<kind>`` counter it must land
in), so the receiver's counters are compared with the sender's ledger exactly: nothing crashed (``errors`` =
0), nothing was lost or double-counted, and every valid sample after every poison datagram was accepted.

The ledger is exact because the mix never sends :data:`RESYNC_COUNT` sequencing poisons (replays, seq/t
jumps) without a valid datagram in between: that many mutually consistent ones are by design a restarted
sender that the receiver follows (``tests/sources/test_pose_stream.py`` tests that rule).
"""

from __future__ import annotations

import collections
import json
import socket
import threading
import time

import numpy as np
import pytest

from uttg_collect.kinematics import load_robot
from uttg_collect.kinematics.fk import ForwardKinematics
from uttg_collect.pipeline.clocks import ClockMapper
from uttg_collect.sources.base import SourceContext
from uttg_collect.sources.pose_codec import encode
from uttg_collect.sources.pose_stream import RESYNC_COUNT, PoseStreamSource

ROBOT = load_robot("aloha")
HOME = ROBOT.home_action
START = ForwardKinematics(ROBOT).from_action(HOME)  # (2, 4, 4): both TCPs at home
HUGE = "9" * 400
#: poisons checked against the stream state (they could form a consistent run if sent back to back)
SEQUENCING = {"replay", "seq_jump", "t_jump"}


class HostileSender:
    """A seeded mix of datagrams for ``address`` with the drop counter each one must land in."""

    def __init__(self, address: tuple[str, int], seed: int, max_datagram: int, clock=time.perf_counter) -> None:
        self.address, self.max_datagram, self.clock = address, max_datagram, clock
        self.rng = np.random.default_rng(seed)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.t0 = clock()
        self.seq = 10_000
        self.recent: collections.deque[bytes] = collections.deque(maxlen=20)
        self.expected: collections.Counter[str] = collections.Counter()
        self.valid_seqs: list[int] = []
        self.sequencing_since_valid = 0
        self.sent = 0
        self.kinds = {
            "garbage": self._garbage,
            "truncated": self._truncated,
            "oversize": self._oversize,
            "nan": self._nan,
            "infinity": self._infinity,
            "huge_int": self._huge_int,
            "far": self._far,
            "beyond_reach": self._beyond,
            "huge_quaternion": self._huge_quaternion,
            "scaled_matrix": self._scaled_matrix,
            "bad_gripper": self._bad_gripper,
            "seq_overflow": self._seq_overflow,
            "t_overflow": self._t_overflow,
            "deep": self._deep,
            "bools": self._bools,
            "replay": self._replay,
            "seq_jump": self._seq_jump,
            "t_jump": self._t_jump,
        }

    # ---- the datagrams ------------------------------------------------------------------------------------
    def now(self) -> float:
        """The sender's clock: its own origin, running with the receiver's."""
        return 100.0 + self.clock() - self.t0

    def poses(self) -> np.ndarray:
        poses = START.copy()
        poses[1, 1, 3] += 0.04 * np.sin(2 * np.pi * 0.5 * (self.now() - 100.0))  # right TCP sideways and back
        return poses

    def _message(self, **fields) -> bytes:
        msg = {"v": 1, "seq": self.seq + 1, "t": self.now(), "poses": self.poses().tolist(), "gripper": [0.2, 0.8]}
        msg.update(fields)
        return json.dumps(msg).encode()

    def valid(self) -> bytes:
        self.seq += 2  # odd seqs stay free for poisons
        data = encode(self.seq, self.now(), self.poses(), [0.2, 0.8])
        self.recent.append(data)
        self.valid_seqs.append(self.seq)
        return data

    def _garbage(self) -> tuple[bytes, str]:
        return b"\xff" + self.rng.bytes(int(self.rng.integers(0, 300))), "malformed"  # never UTF-8

    def _truncated(self) -> tuple[bytes, str]:
        data = self._message()
        return data[: int(self.rng.integers(1, len(data) - 1))], "malformed"

    def _oversize(self) -> tuple[bytes, str]:
        return self.rng.bytes(self.max_datagram + int(self.rng.integers(1, 2000))), "oversize"

    def _nan(self) -> tuple[bytes, str]:
        poses = self.poses()
        poses[self.rng.integers(2), self.rng.integers(3), self.rng.integers(4)] = np.nan
        return self._message(poses=poses.tolist()), "non_finite"

    def _infinity(self) -> tuple[bytes, str]:
        return self._message(t=float("inf") if self.rng.random() < 0.5 else float("nan")), "non_finite"

    def _huge_int(self) -> tuple[bytes, str]:
        """A 400-digit integer as a pose value: json gives a Python int that does not fit a double."""
        body = self._message(poses=[[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]] * 2)
        return body.replace(b"[1, 0, 0, 0,", b"[1, 0, 0, " + HUGE.encode() + b",", 1), "non_finite"

    def _far(self) -> tuple[bytes, str]:
        poses = self.poses()
        poses[self.rng.integers(2), self.rng.integers(3), 3] = float(self.rng.choice([1e300, -1e300, 1e6, -150.0]))
        return self._message(poses=poses.tolist()), "out_of_workspace"

    def _beyond(self) -> tuple[bytes, str]:
        poses = self.poses()
        poses[0, 0, 3] -= 1.5  # 1.5 m beyond the left TCP at home: beyond its reach + margin
        return self._message(poses=poses.tolist()), "out_of_workspace"

    def _huge_quaternion(self) -> tuple[bytes, str]:
        scale = float(self.rng.choice([1e200, 1e-200, 3.0, 0.3]))
        pose = {"xyz": START[0, :3, 3].tolist(), "wxyz": [scale, 0.0, 0.0, 0.0]}
        return self._message(poses=[pose, self.poses()[1].tolist()]), "bad_rotation"

    def _scaled_matrix(self) -> tuple[bytes, str]:
        poses = self.poses()
        poses[1, :3, :3] *= float(self.rng.choice([1e300, 1.1, -1.0]))
        return self._message(poses=poses.tolist()), "bad_rotation"

    def _bad_gripper(self) -> tuple[bytes, str]:
        return self._message(gripper=[0.5, float(self.rng.choice([1e300, -1e300, 5.0]))]), "bad_gripper"

    def _seq_overflow(self) -> tuple[bytes, str]:
        return self._message().replace(f'"seq": {self.seq + 1}'.encode(), f'"seq": {HUGE}'.encode()), "implausible_seq"

    def _t_overflow(self) -> tuple[bytes, str]:
        return self._message(t=float(self.rng.choice([1e300, -1e300, 1e11]))), "implausible_time"

    def _deep(self) -> tuple[bytes, str]:
        depth = int(self.rng.integers(1500, 4000))
        return b'{"seq": 1, "t": 0, "poses": ' + b"[" * depth + b"]" * depth + b"}", "malformed"

    def _bools(self) -> tuple[bytes, str]:
        return self._message(**{str(self.rng.choice(["seq", "t", "v"])): True}), "malformed"

    def _replay(self) -> tuple[bytes, str]:
        return self.recent[int(self.rng.integers(len(self.recent)))], "replayed"

    def _seq_jump(self) -> tuple[bytes, str]:
        return self._message(
            seq=int(self.rng.choice([2**62, 2**63 - 1, -(2**62)])) + int(self.rng.integers(1000))
        ), "implausible_seq"

    def _t_jump(self) -> tuple[bytes, str]:
        return self._message(t=self.now() + float(self.rng.choice([1e6, -1e6, 1e9, -50.0, 30.0]))), "implausible_time"

    # ---- sending ------------------------------------------------------------------------------------------
    def next(self, want_valid: bool) -> tuple[bytes, str]:
        if not self.recent:
            want_valid = True
        kind = None if want_valid else str(self.rng.choice(list(self.kinds)))
        if kind in SEQUENCING and self.sequencing_since_valid >= RESYNC_COUNT - 1:
            kind = None
        if kind is None:
            self.sequencing_since_valid = 0
            return self.valid(), "accepted"
        self.sequencing_since_valid += kind in SEQUENCING
        data, outcome = self.kinds[kind]()
        return data, outcome if outcome == "accepted" else f"dropped_{outcome}"

    def send(self, want_valid: bool) -> None:
        data, outcome = self.next(want_valid)
        self.sock.sendto(data, self.address)
        self.expected[outcome] += 1
        self.sent += 1

    def close(self) -> None:
        self.sock.close()


def _wait_until(predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.0002)
    return True


def _flow_control(source: PoseStreamSource, sender: HostileSender, window: int = 8) -> None:
    """Keep at most ``window`` datagrams (<= 10 kB each) in flight: the kernel's receive buffer (~200 kB by
    default) must never overflow, or the ledger would count datagrams the receiver never saw."""
    if sender.sent - source.stats["received"] > window:
        if not _wait_until(lambda: source.stats["received"] >= sender.sent - window // 2, 10.0):
            raise AssertionError(f"the receiver is stuck at {source.stats['received']} of {sender.sent} datagrams")


def _check_ledger(source: PoseStreamSource, sender: HostileSender) -> None:
    stats = source.stats
    assert stats["received"] == sender.sent  # nothing lost on loopback (flow control) ...
    assert stats["errors"] == 0 and source.failure() is None  # ... nothing crashed ...
    assert stats["resyncs"] == 0
    for key, count in sender.expected.items():  # ... and every datagram landed in the counter it must
        assert stats.get(key, 0) == count, (key, stats.get(key, 0), count)
    assert sum(v for k, v in stats.items() if k.startswith("dropped_")) + stats["accepted"] == sender.sent


def _soak_receiver(n: int, seed: int) -> None:
    source = PoseStreamSource(port=0, robot="aloha")
    source.open(SourceContext(tuple(ROBOT.action_names), HOME, 2, tuple(ROBOT.gripper_indices), now=time.perf_counter))
    sender = HostileSender(source.address, seed, source.max_datagram)
    samples = []
    try:
        for k in range(n):
            sender.send(want_valid=sender.rng.random() < 0.25)
            _flow_control(source, sender)
            if k % 64 == 63:
                samples += source.poll(0.0)
        assert _wait_until(lambda: source.stats["received"] >= sender.sent, 10.0)
        samples += source.poll(0.0)
    finally:
        sender.close()
        source.close()
    _check_ledger(source, sender)
    assert [s.seq for s in samples] == sender.valid_seqs  # every valid sample, in order, after every poison
    mapper = ClockMapper()
    mapped = np.array([mapper.map(s.t, s.t_arrival) for s in samples])
    assert np.all(np.diff(mapped) > 0)  # stamps the follower accepts
    assert set(sender.expected) == {
        "accepted",
        *(
            f"dropped_{k}"
            for k in (  # the mix really mixed
                "malformed",
                "oversize",
                "non_finite",
                "out_of_workspace",
                "bad_rotation",
                "bad_gripper",
                "implausible_seq",
                "implausible_time",
                "replayed",
            )
        ),
    }


def test_hostile_datagram_soak_over_udp() -> None:
    t0 = time.perf_counter()
    _soak_receiver(5_000, seed=0)
    assert time.perf_counter() - t0 < 30.0


def _flood_process(
    address: tuple[str, int], seed: int, max_datagram: int, n: int, valid_period: float, received, sent, results
) -> None:
    """The sender of the live soak, in its own process as a headset's would be: the recording's GIL-heavy
    moments (episode reset, garbage-collector freeze) must not delay datagrams it has already stamped."""
    sender = HostileSender(address, seed, max_datagram)
    try:
        next_valid = time.perf_counter()
        for _ in range(n):
            if sender.sent - received.value > 8:  # flow control, as in _flow_control (received is mirrored)
                if not _wait_until(lambda: received.value >= sender.sent - 4, 30.0):
                    raise AssertionError(f"the receiver is stuck at {received.value} of {sender.sent} datagrams")
            valid = time.perf_counter() >= next_valid
            if valid:
                next_valid = max(next_valid + valid_period, time.perf_counter() - valid_period)
            sender.send(want_valid=valid)
            sent.value = sender.sent
        results.put((dict(sender.expected), sender.valid_seqs, None))
    except BaseException as err:  # noqa: BLE001 - reported by the test
        results.put(({}, [], repr(err)))
    finally:
        sender.close()


@pytest.mark.slow
def test_hostile_datagram_soak_100k_against_a_live_recording() -> None:
    """10**5 datagrams while the live pipeline records: the robot follows the valid ones, within the limits."""
    import multiprocessing

    from uttg_collect import metrics
    from uttg_collect.pipeline.clocks import WallClock
    from uttg_collect.pipeline.episode import EpisodeSpec
    from uttg_collect.pipeline.episode_end import EpisodeEvents
    from uttg_collect.pipeline.episode_loop import run_episode
    from uttg_collect.pipeline.rig import Rig, RigConfig

    n, valid_period = 100_000, 0.02
    source = PoseStreamSource(port=0, rate_hz=1 / valid_period, robot="aloha")
    clock = WallClock()
    rig = Rig(RigConfig(robot="aloha", cameras=()), source)
    rig.open_source(clock.now)
    events = EpisodeEvents()
    ctx = multiprocessing.get_context("spawn")
    received, sent, results = ctx.Value("q", 0), ctx.Value("q", 0), ctx.Queue()
    done = threading.Event()
    outcome: dict = {}

    def supervise() -> None:
        """Mirror the receiver's count for the sender's flow control; end the episode when all arrived."""
        flood = ctx.Process(
            target=_flood_process,
            args=(source.address, 1, source.max_datagram, n, valid_period, received, sent, results),
            daemon=True,
        )
        flood.start()
        try:
            while flood.is_alive() or source.stats["received"] < sent.value:
                received.value = source.stats["received"]
                time.sleep(0.0005)
                if not flood.is_alive() and time.monotonic() > outcome.setdefault("drain_until", time.monotonic() + 10):
                    break
            received.value = source.stats["received"]
            outcome["ledger"] = results.get(timeout=30)
            time.sleep(0.3)  # the last valid samples reach the planner
        finally:
            flood.join(timeout=30)
            done.set()
            events.request("next")

    rig.planner_process()  # started before the flood: its start-up takes a second
    supervisor = threading.Thread(target=supervise, daemon=True)
    t0 = time.perf_counter()
    supervisor.start()
    try:
        result = run_episode(rig, EpisodeSpec(0, 0, 900.0), None, events, clock=clock)
    finally:
        done.wait(timeout=120)
        rig.close()
    wall = time.perf_counter() - t0
    expected, valid_seqs, error = outcome["ledger"]
    assert error is None, error
    assert result.reason != "time limit" and not result.discard, result.reason
    ledger = HostileSender.__new__(HostileSender)  # the child's ledger, for _check_ledger
    ledger.sent, ledger.expected = sum(expected.values()), collections.Counter(expected)
    _check_ledger(source, ledger)
    assert ledger.sent == n
    arrays = result.log.arrays()
    seqs = arrays["input_seq"]
    first = valid_seqs.index(int(seqs[0]))  # valid samples before the episode started were drained
    assert seqs.tolist() == valid_seqs[first:]  # the pipeline saw every valid one, in order
    assert len(seqs) > 0.8 * len(valid_seqs)
    assert np.isin(arrays["target_status"], (0, 1)).mean() > 0.95  # and they drove the robot
    t, q = result.log.commands()
    dt = 1.0 / rig.config.generator.rate_out
    arm, grippers = list(ROBOT.arm_indices), list(ROBOT.gripper_indices)
    assert np.all(np.isfinite(q))
    assert metrics.limit_violations(q[:, arm], dt, rig.limits.subset(arm)) == 0  # position, v, a and jerk
    assert q[:, grippers].min() >= 0.0 and q[:, grippers].max() <= 1.0
    assert np.ptp(q[:, 7]) > 0.02  # the right waist followed the sideways motion
    assert q[-1, 13] == pytest.approx(0.8, abs=0.05)  # gripper from the valid datagrams
    print(f"soak: {n} datagrams in {wall:.1f} s, {len(seqs)} valid samples recorded, {dict(source.stats)}")
