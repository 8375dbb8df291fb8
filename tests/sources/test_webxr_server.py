"""The WebXR server over real WebSockets (a Python device speaking the page's protocol): the token, one
controller at a time, the clock estimate under an asymmetric jittery link with a known offset, arm mapping,
pose jumps, and 10**4 hostile messages."""

from __future__ import annotations

import json
import random
import time

import numpy as np
import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect as sync_connect

from tests.sources.webxr_helpers import HOME_TCP, DelayProxy, Device, hand, open_source, pose_message, wait_until
from uttg_collect.sources.webxr.clutch import JUMP_M

TOKEN = "T0ken-for-the-tests_0123"


def _status(url: str) -> int:
    try:
        with sync_connect(url, open_timeout=5):
            return 101
    except InvalidStatus as err:
        return err.response.status_code


def _ws(source, token: str = TOKEN) -> str:
    return f"ws://127.0.0.1:{source.port}/ws?token={token}"


def test_token_and_single_controller_are_enforced() -> None:
    source = open_source(token=TOKEN)
    device = Device(_ws(source))
    try:
        assert _status(_ws(source, "wrong-token-wrong-token")) == 403
        assert _status(f"ws://127.0.0.1:{source.port}/ws") == 403
        device.connect()
        assert wait_until(lambda: source._server is not None and source._server.peer is not None)
        assert _status(_ws(source)) == 409  # a second controller is refused
        assert source.stats["refused_token"] == 2 and source.stats["refused_busy"] == 1
    finally:
        device.close()
        source.close()


def test_takeover_closes_the_first_controller() -> None:
    source = open_source(token=TOKEN, allow_takeover=True)
    first, second = Device(_ws(source)), Device(_ws(source))
    try:
        first.connect()
        assert wait_until(lambda: len(first.pings) > 0)
        second.connect()
        assert wait_until(lambda: source.stats["takeovers"] == 1)
        assert wait_until(lambda: first.ws is not None and first.ws.close_code == 4001)
    finally:
        first.close()
        second.close()
        source.close()


def test_clock_offset_under_an_asymmetric_jittery_link() -> None:
    """Uplink 5 ms + exponential jitter (mean 15 ms, capped at 50 ms), downlink uniform 5..50 ms; the device
    clock runs 1234.5678 s ahead of the server's. Target: the estimate within 2 ms."""
    rng = random.Random(7)
    offset = 1234.5678
    source = open_source(token=TOKEN, ping_interval_s=0.02)
    proxy = DelayProxy(source.port, up=lambda: 0.005 + min(rng.expovariate(1 / 0.015), 0.045),
                       down=lambda: rng.uniform(0.005, 0.050))  # fmt: skip
    device = Device(f"ws://127.0.0.1:{proxy.port}/ws?token={TOKEN}", offset_s=offset)
    try:
        device.connect()
        assert wait_until(lambda: source.stats["pongs"] >= 150, 30.0)
        device.send(pose_message(1, device.now_ms(), [hand("right")]))
        assert wait_until(lambda: source.stats["accepted"] == 1)
        clock = source.describe()["clock"]
        error_ms = abs(clock["offset_ms"] - 1e3 * offset)
        print(f"clock offset error {error_ms:.3f} ms after {clock['exchanges']} exchanges, {clock}")
        assert error_ms <= 2.0
        assert clock["rtt_ms_min"] >= 10.0  # the delays really were there
        (sample,) = source.poll(0.0)
        assert sample.t <= sample.t_arrival and sample.t_arrival - sample.t >= 0.003  # uplink >= 5 ms (- error)
    finally:
        device.close()
        proxy.close()
        source.close()


def test_hands_drive_their_arms_and_jumps_are_dropped() -> None:
    source = open_source(token=TOKEN)
    device = Device(_ws(source))
    try:
        device.connect()
        assert wait_until(lambda: source.stats["pongs"] > 0)
        t = device.now_ms()
        left, right = (0.2, 1.2, -0.3), (-0.2, 1.2, -0.3)
        device.send(pose_message(1, t, [hand("left", left), hand("right", right, pinch_m=0.0)]))  # engage
        moved = (left[0], left[1] + 0.03, left[2])  # left hand 3 cm up
        device.send(pose_message(2, t + 15, [hand("left", moved), hand("right", right, pinch_m=0.0)]))
        jumped = (left[0] + 3 * JUMP_M, left[1], left[2])
        device.send(pose_message(3, t + 30, [hand("left", jumped), hand("right", right)]))
        device.send(pose_message(2, t + 31, [hand("left", moved), hand("right", right)]))  # seq 2 again
        assert wait_until(lambda: source.stats["accepted"] == 2 and source.stats["dropped_out_of_order"] == 1)
        samples = source.poll(0.0)
        assert source.stats["dropped_pose_jump"] == 1
        last = samples[-1]
        assert np.allclose(last.poses[0][:3, 3], HOME_TCP[0][:3, 3] + [0, 0, 0.03], atol=1e-9)  # up = robot +z
        assert np.allclose(last.poses[1], HOME_TCP[1])
        assert last.gripper is not None and last.gripper[1] == 0.0  # the right hand pinched
        assert samples[0].t < samples[1].t
    finally:
        device.close()
        source.close()


def _hostile(rng: random.Random, t_ms: float, seq: int) -> tuple[str | bytes, str]:
    """One hostile message and the counter it must land in."""
    good = json.loads(pose_message(seq, t_ms, [hand("right")]))
    kind = rng.choice(["garbage", "binary", "nan", "inf", "huge", "schema", "type", "deep", "bool", "rotation",
                       "far", "gripper", "bad_pong", "time", "seq"])  # fmt: skip
    if kind == "garbage":
        return "".join(chr(rng.randrange(32, 0x3000)) for _ in range(rng.randrange(1, 80))), "dropped_malformed"
    if kind == "binary":
        return rng.randbytes(rng.randrange(1, 200)), "dropped_binary"
    if kind == "nan":
        return json.dumps(good).replace("[0.0, 1.2", "[0.0, NaN", 1), "dropped_non_finite"
    if kind == "inf":
        return json.dumps(good).replace("[0.0, 1.2", "[0.0, 1e400", 1), "dropped_non_finite"
    if kind == "huge":
        return json.dumps({**good, "pad": "x" * rng.randrange(9000, 60000)}), "dropped_oversize"
    if kind == "schema":
        return json.dumps({**good, "inputs": {"hand": "right"}}), "dropped_malformed"
    if kind == "type":
        return json.dumps({**good, "type": "drive"}), "dropped_malformed"
    if kind == "deep":
        return "[" * 3000 + "]" * 3000, "dropped_malformed"
    if kind == "bool":
        return json.dumps({**good, "seq": True}), "dropped_malformed"
    if kind == "rotation":
        good["inputs"][0]["q"] = [0.0, 0.0, 0.0, 3.0]
        return json.dumps(good), "dropped_bad_rotation"
    if kind == "far":
        good["inputs"][0]["p"] = [1e6, 0.0, 0.0]
        return json.dumps(good), "dropped_out_of_workspace"
    if kind == "gripper":
        good["inputs"][0]["grip"] = -9
        return json.dumps(good), "dropped_bad_gripper"
    if kind == "bad_pong":
        return json.dumps({"type": "pong", "id": 10**9, "t1": 1.0, "t2": 2.0}), "dropped_bad_pong"
    if kind == "time":
        return json.dumps({**good, "t": 1e300}), "dropped_implausible_time"
    return json.dumps({**good, "seq": -5}), "dropped_implausible_seq"


def test_ten_thousand_hostile_messages_are_counted_and_the_server_lives() -> None:
    rng = random.Random(3)
    source = open_source(token=TOKEN)
    device = Device(_ws(source))
    expected: dict[str, int] = {}
    wrong_tokens = 0
    try:
        device.connect()
        assert wait_until(lambda: source.stats["pongs"] >= 1)
        t0 = time.perf_counter()
        for k in range(10_000):
            data, counter = _hostile(rng, device.now_ms(), k + 1)
            device.send(data)
            expected[counter] = expected.get(counter, 0) + 1
            if k % 100 == 0:
                assert _status(_ws(source, f"guess{k:020d}")) == 403
                wrong_tokens += 1
        assert wait_until(lambda: sum(source.stats[c] for c in expected) == 10_000, 60.0)
        wall = time.perf_counter() - t0
        assert source.stats["accepted"] == 0 and source.stats["errors"] == 0
        for counter, n in expected.items():
            assert source.stats[counter] == n, counter
        assert source.stats["refused_token"] == wrong_tokens
        drops = {k: v for k, v in source.stats.items() if k.startswith("dropped_") and v}
        print(f"hostile: 10000 messages + {wrong_tokens} wrong tokens in {wall:.1f} s: {drops}")
        device.send(pose_message(10**6, device.now_ms(), [hand("right")]))  # the controller still works
        assert wait_until(lambda: source.stats["accepted"] == 1)
        device.send("x" * 70_000)  # beyond the hard frame limit: this connection is closed, the server lives
        assert wait_until(lambda: device.ws is not None and device.ws.close_code is not None)
        again = Device(_ws(source))
        again.connect()
        assert wait_until(lambda: len(again.pings) > 0)
        again.close()
    finally:
        device.close()
        source.close()


@pytest.mark.parametrize("path", ["/", "/?token=nope-nope-nope-nope"])
def test_the_page_needs_the_token(path: str) -> None:
    import urllib.error
    import urllib.request

    source = open_source(token=TOKEN)
    try:
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(f"http://127.0.0.1:{source.port}{path}", timeout=5)
        assert err.value.code == 403
        page = urllib.request.urlopen(f"http://127.0.0.1:{source.port}/?token={TOKEN}", timeout=5).read()
        assert b"app.js" in page
        assert b"sendFrame" in urllib.request.urlopen(f"http://127.0.0.1:{source.port}/app.js", timeout=5).read()
    finally:
        source.close()
