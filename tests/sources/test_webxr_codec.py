"""The WebXR source's parts on their own: the message codec (hypothesis), the clock estimate, the clutch,
the pinch mapping, the certificate and the configuration rules."""

from __future__ import annotations

import json
import math
import random
import stat

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uttg_collect.sources.base import SourceConfigError
from uttg_collect.sources.webxr.clock_sync import ClockSync
from uttg_collect.sources.webxr.clutch import BASE_FROM_XR, JUMP_M, ArmClutch
from uttg_collect.sources.webxr.codec import (
    DECODE_KINDS,
    MessageError,
    PongMessage,
    PoseMessage,
    decode,
)
from uttg_collect.sources.webxr.security import certificate, check_token, read_token
from uttg_collect.sources.webxr.source import WebXRSource, pinch_opening

VALID = {"type": "pose", "seq": 3, "t": 1234.5, "device": "controllers",
         "inputs": [{"hand": "left", "p": [0.1, 1.2, -0.3], "q": [0, 0, 0, 1], "clutch": True, "grip": 0.4}]}  # fmt: skip

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=6), inner, max_size=5),
    max_leaves=30,
)


def test_a_valid_pose_message_decodes() -> None:
    msg = decode(json.dumps(VALID))
    assert isinstance(msg, PoseMessage) and msg.seq == 3 and msg.t == pytest.approx(1.2345)
    assert msg.inputs[0].hand == "left" and msg.inputs[0].grip == 0.4
    assert np.allclose(msg.inputs[0].pose[:3, 3], [0.1, 1.2, -0.3])
    assert isinstance(decode('{"type":"pong","id":1,"t1":5,"t2":6}'), PongMessage)


@pytest.mark.parametrize(
    ("mutate", "kind"),
    [
        (lambda m: m.update(seq=True), "malformed"),
        (lambda m: m.update(seq=2**60), "implausible_seq"),
        (lambda m: m.update(t=-1), "implausible_time"),
        (lambda m: m["inputs"][0].update(p=[float("nan"), 0, 0]), "non_finite"),
        (lambda m: m["inputs"][0].update(p=[1e300, 0, 0]), "out_of_workspace"),
        (lambda m: m["inputs"][0].update(q=[0, 0, 0, 2]), "bad_rotation"),
        (lambda m: m["inputs"][0].update(grip=7), "bad_gripper"),
        (lambda m: m["inputs"][0].update(pinch_m=-0.1), "bad_gripper"),
        (lambda m: m["inputs"].append(dict(m["inputs"][0])), "malformed"),
        (lambda m: m["inputs"][0].update(clutch=1), "malformed"),
        (lambda m: m.update(type="shell"), "malformed"),
        (lambda m: m.update(device="x" * 9), "malformed"),
    ],
)
def test_each_bad_field_has_its_drop_kind(mutate, kind: str) -> None:
    msg = json.loads(json.dumps(VALID))
    mutate(msg)
    with pytest.raises(MessageError) as err:
        decode(json.dumps(msg))
    assert err.value.kind == kind


def test_binary_oversize_and_deep_messages_are_refused() -> None:
    for data, kind in [(b"{}", "binary"), ("[" * 100_000, "oversize"), ("[" * 5000 + "]" * 5000, "malformed")]:
        with pytest.raises(MessageError) as err:
            decode(data, max_bytes=20_000)
        assert err.value.kind == kind


@settings(max_examples=400, deadline=None)
@given(st.text(max_size=300) | st.binary(max_size=300) | json_values.map(json.dumps))
def test_any_input_decodes_or_raises_a_known_kind(data) -> None:
    try:
        decode(data)
    except MessageError as err:
        assert err.kind in DECODE_KINDS


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(st.sampled_from(["hand", "p", "q", "clutch", "grip", "pinch_m", "x"]), json_values, max_size=7))
def test_hostile_inputs_give_physical_poses_or_a_known_kind(item: dict) -> None:
    msg = {**VALID, "inputs": [item]}
    try:
        out = decode(json.dumps(msg))
    except MessageError as err:
        assert err.kind in DECODE_KINDS
        return
    assert isinstance(out, PoseMessage)
    pose = out.inputs[0].pose
    assert np.isfinite(pose).all() and np.allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-9)
    assert out.inputs[0].grip is None or 0.0 <= out.inputs[0].grip <= 1.0


def test_clock_estimate_keeps_the_least_delayed_exchange() -> None:
    rng = random.Random(1)
    sync, offset, t = ClockSync(), 42.0, 100.0
    for _ in range(200):
        up, down = 0.005 + rng.expovariate(1 / 0.02), 0.005 + rng.uniform(0.0, 0.045)
        t1 = t + up + offset
        t2 = t1 + 0.0002
        assert sync.add(t, t1, t2, t2 - offset + down)
        t += 0.1
    assert abs(sync.offset - offset) < 0.002
    assert sync.summary()["rtt_ms_min"] >= 10.0
    assert not sync.add(10.0, 5.0, 4.0, 11.0)  # the device answered before it was asked: ignored


def test_clutch_moves_relative_to_the_engage_pose_and_reanchors() -> None:
    start = np.eye(4)
    start[:3, 3] = [0.3, 0.0, 0.2]
    clutch = ArmClutch(start.copy(), scale=2.0)
    device = np.eye(4)
    device[:3, 3] = [5.0, 1.0, 5.0]  # anywhere in the room: only motion counts
    assert not clutch.update(device, True, 0.0)  # engage: anchor, no motion
    device[2, 3] -= 0.05  # 5 cm ahead (XR -z)
    assert clutch.update(device.copy(), True, 0.02)
    assert np.allclose(clutch.target[:3, 3], [0.4, 0.0, 0.2])  # 2 x 5 cm along the robot's +x
    held = clutch.target.copy()
    device[1, 3] += 0.08  # released: the hand moves up, the arm stays
    assert not clutch.update(device.copy(), False, 0.04)
    assert np.allclose(clutch.target, held)
    clutch.update(device.copy(), True, 0.06)  # re-engage here: no jump
    assert np.allclose(clutch.target, held)
    device[1, 3] += 0.01
    clutch.update(device.copy(), True, 0.08)
    assert np.allclose(clutch.target[:3, 3], held[:3, 3] + [0, 0, 0.02])
    far = device.copy()
    far[0, 3] += 2 * JUMP_M
    assert clutch.jumped(far, 0.1) and not clutch.jumped(far, 1.0)  # a glitch, unless after a long gap


def test_clutch_rotates_in_the_robot_frame() -> None:
    clutch = ArmClutch(np.eye(4))
    device = np.eye(4)
    clutch.update(device, True, 0.0)
    yaw = np.eye(4)
    a = math.radians(20)
    yaw[:3, :3] = [[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]]  # about XR +y (up)
    clutch.update(yaw, True, 0.01)
    expected = BASE_FROM_XR @ yaw[:3, :3] @ BASE_FROM_XR.T  # about the robot's +z
    assert np.allclose(clutch.target[:3, :3], expected)
    assert expected[0, 1] == pytest.approx(-math.sin(a))


def test_pinch_maps_to_an_opening() -> None:
    assert pinch_opening(0.0) == 0.0 and pinch_opening(0.2) == 1.0
    assert 0.0 < pinch_opening(0.04) < 1.0


def test_an_exposed_bind_needs_tls_and_the_certificate_is_private(tmp_path) -> None:
    with pytest.raises(SourceConfigError, match="needs TLS"):
        WebXRSource(host="0.0.0.0", tls=False)
    cert = certificate("0.0.0.0", tmp_path)
    assert stat.S_IMODE((tmp_path / "webxr-key.pem").stat().st_mode) == 0o600
    assert len(cert.fingerprint.split(":")) == 32
    again = certificate("0.0.0.0", tmp_path)  # kept, not regenerated
    assert again.fingerprint == cert.fingerprint
    assert cert.ssl_context() is not None


def test_tokens(tmp_path) -> None:
    assert check_token("abc", "abc") and not check_token(None, "abc") and not check_token("abd", "abc")
    (tmp_path / "short").write_text("abc\n")
    with pytest.raises(SourceConfigError, match="at least 16"):
        read_token(str(tmp_path / "short"))
    (tmp_path / "ok").write_text("A" * 22 + "\n")
    assert read_token(str(tmp_path / "ok")) == "A" * 22
