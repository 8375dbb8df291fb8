"""Pose-stream datagrams and the UDP receiver over loopback, including every kind of rejected datagram."""

from __future__ import annotations

import json
import socket
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uttg_collect.sources.base import SourceConfigError, SourceContext, SourceStartError
from uttg_collect.sources.pose_codec import DatagramError, decode, encode, sign, split_mac, verify
from uttg_collect.sources.pose_stream import PoseStreamSource, is_loopback

SECRET = b"0123456789abcdef-shared"


def _pose(x: float = 0.1) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, 3] = [x, 0.5, 0.3]
    return pose


def _context(num_poses: int = 2) -> SourceContext:
    names = tuple(f"j{i}" for i in range(14))
    return SourceContext(names, np.zeros(14), num_poses, (6, 13), now=time.perf_counter)


# ---- codec -----------------------------------------------------------------------------------------
def test_round_trip_matrix_and_gripper() -> None:
    msg = decode(encode(7, 1.5, np.stack([_pose(0.1), _pose(0.2)]), [0.2, 1.4]), 2, 2)
    assert msg.seq == 7 and msg.t == 1.5
    assert msg.poses[1, 0, 3] == pytest.approx(0.2)
    assert msg.gripper.tolist() == [0.2, 1.0]  # clipped into 0..1


def test_quaternion_forms_agree() -> None:
    half = np.sqrt(0.5)
    body_wxyz = json.dumps({"seq": 1, "t": 0.0, "poses": [{"xyz": [1, 2, 3], "wxyz": [half, 0, 0, half]}]})
    body_xyzw = json.dumps({"seq": 1, "t": 0.0, "poses": [{"xyz": [1, 2, 3], "xyzw": [0, 0, half, half]}]})
    a, b = decode(body_wxyz.encode(), 1, 0).poses[0], decode(body_xyzw.encode(), 1, 0).poses[0]
    assert np.allclose(a, b)
    assert np.allclose(a[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)  # 90 deg about z
    assert a[:3, 3].tolist() == [1, 2, 3]


@pytest.mark.parametrize(
    "body",
    [
        b"not json",
        b"[1, 2]",
        b'{"seq": 1, "t": 0, "poses": []}',
        b'{"seq": "1", "t": 0, "poses": [[1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]]}',
        b'{"seq": 1, "t": NaN, "poses": [[1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]]}',
        b'{"seq": 1, "t": 0, "poses": [[2,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]]}',
        b'{"seq": 1, "t": 0, "poses": [{"xyz": [0, 0, 0], "wxyz": [0, 0, 0, 0]}]}',
        b'{"v": 9, "seq": 1, "t": 0, "poses": [[1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]]}',
        b'{"seq": 1, "t": 0, "poses": [[1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]], "gripper": [0.5, 0.5]}',
    ],
)
def test_malformed_bodies_raise_datagram_error(body: bytes) -> None:
    with pytest.raises(DatagramError):
        decode(body, 1, 1)


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_arbitrary_bytes_never_raise_anything_else(data: bytes) -> None:
    body, _ = split_mac(data)
    try:
        decode(body, 2, 2)
    except DatagramError:
        pass


def test_hmac_signature() -> None:
    datagram = sign(b'{"seq": 1}', SECRET)
    body, mac = split_mac(datagram)
    assert body == b'{"seq": 1}' and verify(body, mac, SECRET)
    assert not verify(body, mac, b"another-secret-of-16+")
    assert not verify(b'{"seq": 2}', mac, SECRET)
    assert not verify(body, None, SECRET)


# ---- receiver ----------------------------------------------------------------------------------------
def _collect(source: PoseStreamSource, expected: int, timeout: float = 3.0) -> list:
    samples, deadline = [], time.monotonic() + timeout
    while len(samples) < expected and time.monotonic() < deadline:
        source.wait(0.05)
        samples += source.poll(0.0)
    return samples


def _wait_counted(source: PoseStreamSource, total: int, timeout: float = 3.0) -> None:
    deadline = time.monotonic() + timeout
    while source.stats["received"] < total and time.monotonic() < deadline:
        time.sleep(0.01)


@pytest.fixture
def receiver():
    sources = []

    def make(**kwargs) -> PoseStreamSource:
        source = PoseStreamSource(port=0, **kwargs)
        source.open(_context())
        sources.append(source)
        return source

    yield make
    for source in sources:
        source.close()


def test_loopback_receiver_delivers_valid_datagrams(receiver) -> None:
    source = receiver()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    poses = np.stack([_pose(0.1), _pose(0.2)])
    for k in range(5):
        sock.sendto(encode(100 + k, 10.0 + 0.04 * k, poses, [0.5, 0.5]), source.address)
    samples = _collect(source, 5)
    sock.close()
    assert [s.seq for s in samples] == [100, 101, 102, 103, 104]
    assert samples[0].poses.shape == (2, 4, 4) and samples[0].kind == "poses"
    assert samples[2].t == pytest.approx(10.08)
    assert source.stats["accepted"] == 5 and source.foreign_clock


def test_rejected_datagrams_are_dropped_counted_and_the_receiver_survives(receiver) -> None:
    source = receiver(secret=SECRET)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    poses = np.stack([_pose(0.1), _pose(0.2)])
    send = lambda data: sock.sendto(data, source.address)  # noqa: E731
    send(encode(10, 1.0, poses, secret=SECRET))  # accepted
    send(encode(11, 1.1, poses))  # unsigned
    send(encode(12, 1.2, poses, secret=b"wrong-secret-0123456"))  # wrong key
    send(sign(b"{not json", SECRET))  # malformed, correctly signed
    send(sign(json.dumps({"seq": 13, "t": 1.3, "poses": [[0] * 16, [0] * 16]}).encode(), SECRET))  # bad poses
    send(encode(10, 1.0, poses, secret=SECRET))  # replayed
    send(encode(9, 0.9, poses, secret=SECRET))  # older seq: out of order
    send(encode(14, 0.5, poses, secret=SECRET))  # newer seq, older stamp: out of order
    send(b"x" * 9000)  # oversize
    send(encode(15, 1.5, poses, secret=SECRET))  # accepted: still alive
    _wait_counted(source, 10)
    samples = _collect(source, 2)
    sock.close()
    assert [s.seq for s in samples] == [10, 15]
    stats = source.stats
    assert stats["dropped_unauthenticated"] == 2
    assert stats["dropped_malformed"] == 2
    assert stats["dropped_replayed"] == 1
    assert stats["dropped_out_of_order"] == 2
    assert stats["dropped_oversize"] == 1
    assert stats["accepted"] == 2 and source.failure() is None


def test_non_loopback_bind_requires_a_secret() -> None:
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("")
    with pytest.raises(SourceConfigError, match="secret"):
        PoseStreamSource(host="0.0.0.0")
    with pytest.raises(SourceConfigError, match="16 bytes"):
        PoseStreamSource(host="0.0.0.0", secret=b"short")
    PoseStreamSource(host="0.0.0.0", secret=SECRET)  # configured, not opened


def test_port_in_use_names_the_port(receiver) -> None:
    first = receiver()
    port = first.address[1]
    with pytest.raises(SourceStartError, match=f"127.0.0.1:{port}"):
        PoseStreamSource(port=port).open(_context())


def test_config_secret_from_file_or_environment(tmp_path, monkeypatch) -> None:
    from uttg_collect.pipeline.source_factory import build_source
    from uttg_collect.sources.configs import PoseStreamSourceConfig

    monkeypatch.delenv("UTTG_POSE_SECRET", raising=False)
    with pytest.raises(SourceConfigError, match="UTTG_POSE_SECRET"):
        build_source(PoseStreamSourceConfig(host="0.0.0.0"), "aloha")
    secret = tmp_path / "secret"
    secret.write_bytes(SECRET + b"\n")
    assert build_source(PoseStreamSourceConfig(host="0.0.0.0", secret_file=str(secret)), "aloha").secret == SECRET
    monkeypatch.setenv("UTTG_POSE_SECRET", SECRET.decode())
    assert build_source(PoseStreamSourceConfig(host="0.0.0.0"), "aloha").secret == SECRET


def test_sender_script_streams_a_joint_recording(receiver, tmp_path) -> None:
    import importlib.util
    from pathlib import Path

    from uttg_collect.kinematics import load_robot

    script = Path(__file__).resolve().parents[2] / "scripts" / "send_pose_stream.py"
    spec = importlib.util.spec_from_file_location("send_pose_stream", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    home = load_robot("aloha").home_action
    np.savez(tmp_path / "rec.npz", timestamp=np.arange(10) / 50.0, action=np.tile(home, (10, 1)))
    secret = tmp_path / "secret"
    secret.write_bytes(SECRET)
    source = receiver(secret=SECRET)
    host, port = source.address
    assert module.main([str(tmp_path / "rec.npz"), "--host", host, "--port", str(port), "--secret-file",
                        str(secret), "--speed", "5"]) == 0
    samples = _collect(source, 10)
    assert len(samples) == 10 and source.stats["accepted"] == 10
    assert samples[0].gripper == pytest.approx(home[[6, 13]])
