"""Pose-stream datagrams and the UDP receiver over loopback, including every kind of rejected datagram."""

from __future__ import annotations

import json
import socket
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, example, given, settings
from hypothesis import strategies as st

from uttg_collect.kinematics import load_robot
from uttg_collect.kinematics.workspace import arm_reaches
from uttg_collect.pipeline.clocks import ClockMapper
from uttg_collect.sources.base import SourceConfigError, SourceContext, SourceStartError
from uttg_collect.sources.pose_codec import (
    DECODE_KINDS,
    MAX_ABS_STAMP_S,
    ORTHONORMAL_TOL,
    DatagramError,
    Workspace,
    decode,
    encode,
    sign,
    split_mac,
    verify,
)
from uttg_collect.sources.pose_stream import RESYNC_COUNT, RESYNC_GAP_S, STAT_KEYS, PoseStreamSource, is_loopback

SECRET = b"0123456789abcdef-shared"


def _pose(x: float = 0.1) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, 3] = [x, 0.5, 0.3]
    return pose


ALOHA_ACTIONS = tuple(load_robot("aloha").action_names)


def _context(num_poses: int = 2) -> SourceContext:
    return SourceContext(ALOHA_ACTIONS, np.zeros(14), num_poses, (6, 13), now=time.perf_counter)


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
        source = PoseStreamSource(port=0, **{"robot": "aloha", **kwargs})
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
    assert (
        module.main(
            [
                str(tmp_path / "rec.npz"),
                "--host",
                host,
                "--port",
                str(port),
                "--secret-file",
                str(secret),
                "--speed",
                "5",
            ]
        )
        == 0
    )
    samples = _collect(source, 10)
    assert len(samples) == 10 and source.stats["accepted"] == 10
    assert samples[0].gripper == pytest.approx(home[[6, 13]])


# ---- hostile values: by physics, not just by type (issue 17, items 2-3) --------------------------------------
ALOHA_REACH = arm_reaches(load_robot("aloha"))
WORKSPACE = Workspace(np.stack([r.center for r in ALOHA_REACH]), np.array([r.reach + 0.25 for r in ALOHA_REACH]))
IDENTITY = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
HUGE_INT = "9" * 400


def _body(**fields) -> bytes:
    msg = {"v": 1, "seq": 1, "t": 0.5, "poses": [_pose(0.1).tolist(), _pose(0.2).tolist()], **fields}
    return json.dumps(msg).encode()


def _kind(body: bytes, workspace: Workspace | None = WORKSPACE) -> str:
    with pytest.raises(DatagramError) as info:
        decode(body, 2, 2, workspace)
    return info.value.kind


@pytest.mark.parametrize(
    ("body", "kind"),
    [
        (_body().replace(b'"seq": 1', b'"seq": ' + HUGE_INT.encode()), "implausible_seq"),
        (_body().replace(b'"t": 0.5', b'"t": ' + HUGE_INT.encode()), "non_finite"),
        (_body().replace(b'"t": 0.5', b'"t": -' + HUGE_INT.encode()), "non_finite"),
        (_body().replace(b"[[1.0, 0.0, 0.0, 0.1]", b"[[1.0, 0.0, 0.0, " + HUGE_INT.encode() + b"]", 1), "non_finite"),
        (
            _body(poses=[{"xyz": [-1e300, 0, 0], "wxyz": [1, 0, 0, 0]}, {"xyz": [0, 0.5, 0.3], "wxyz": [1, 0, 0, 0]}]),
            "out_of_workspace",
        ),
        (_body(poses=[[1, 0, 0, -1e300, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1], IDENTITY]), "out_of_workspace"),
        (
            _body(
                poses=[{"xyz": [0, 0.5, 0.3], "wxyz": [1e200, 0, 0, 0]}, {"xyz": [0, 0.5, 0.3], "wxyz": [1, 0, 0, 0]}]
            ),
            "bad_rotation",
        ),
        (
            _body(
                poses=[{"xyz": [0, 0.5, 0.3], "xyzw": [0, 0, 1e-200, 0]}, {"xyz": [0, 0.5, 0.3], "wxyz": [1, 0, 0, 0]}]
            ),
            "bad_rotation",
        ),
        (_body(poses=[[1e300, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1], IDENTITY]), "bad_rotation"),
        (_body(seq=2**62, t=1e300), "implausible_time"),
        (_body(seq=2**63), "implausible_seq"),
        (_body(t=-1e11), "implausible_time"),
        (_body().replace(b'"t": 0.5', b'"t": NaN'), "non_finite"),
        (_body().replace(b'"t": 0.5', b'"t": Infinity'), "non_finite"),
        (_body().replace(b'"t": 0.5', b'"t": 1e400'), "non_finite"),
        (_body(poses=[{"xyz": [float("nan"), 0, 0], "wxyz": [1, 0, 0, 0]}, IDENTITY]), "non_finite"),
        (_body(gripper=[0.5, float("-inf")]), "non_finite"),
        (_body(gripper=[0.5, 1e300]), "bad_gripper"),
        (_body(gripper=[-0.6, 0.5]), "bad_gripper"),
        (_body(seq=True), "malformed"),
        (_body(t=True), "malformed"),
        (_body(v=True), "malformed"),
        (_body(gripper=[True, 0.5]), "malformed"),
        (_body(poses=[[True, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1], IDENTITY]), "malformed"),
        (_body(t="1.5"), "malformed"),
        (_body(poses=[{"xyz": [[0], 0, 0], "wxyz": [1, 0, 0, 0]}, IDENTITY]), "malformed"),
        (_body(poses={"xyz": [0, 0, 0]}), "malformed"),
        (b"[" * 5000 + b"]" * 5000, "malformed"),
        (b'{"seq": 1, "t": 0, "poses": ' + b"[" * 3000 + b"]" * 3000 + b"}", "malformed"),
        (b'{"seq": 1, "t": 0, "poses": [' + b"1" * 5000 + b"]}", "malformed"),  # beyond the int digit limit
        (b'{"seq": 1, "t": 0.5, "poses": []} ' + b" " * 70000, "oversize"),
        (b"\xff\xfe{}", "malformed"),
    ],
)
def test_hostile_values_raise_datagram_error_of_their_kind(body: bytes, kind: str) -> None:
    assert _kind(body) == kind


def test_the_workspace_bound_is_the_robots_reach_plus_margin() -> None:
    from uttg_collect.kinematics.fk import ForwardKinematics

    robot = load_robot("aloha")
    fk = ForwardKinematics(robot)
    q = robot.home_joints.copy()
    q[list(robot.arm_joint_indices)[1:3]] = 0.0  # shoulder and elbow straight: an arm nearly at full reach
    poses = fk.from_joints(q)
    far = np.linalg.norm(poses[0, :3, 3] - WORKSPACE.centers[0])
    assert far > 0.8 * ALOHA_REACH[0].reach
    assert decode(encode(1, 0.0, poses), 2, 2, WORKSPACE).poses == pytest.approx(poses)  # reachable: accepted
    direction = (poses[0, :3, 3] - WORKSPACE.centers[0]) / far
    out = poses.copy()
    out[0, :3, 3] = WORKSPACE.centers[0] + direction * (WORKSPACE.radii[0] + 0.01)
    assert _kind(encode(1, 0.0, out)) == "out_of_workspace"
    out[0, :3, 3] = WORKSPACE.centers[0] + direction * (WORKSPACE.radii[0] - 0.01)  # beyond reach, inside margin
    assert decode(encode(1, 0.0, out), 2, 2, WORKSPACE).poses[0, :3, 3] == pytest.approx(out[0, :3, 3])


def test_slightly_unnormalized_quaternions_are_normalized_and_grippers_clipped() -> None:
    body = _body(
        poses=[{"xyz": [0, 0.5, 0.3], "wxyz": [0, 0, 0, 1.05]}, {"xyz": [0, 0.5, 0.3], "wxyz": [0.95, 0, 0, 0]}],
        gripper=[1.4, -0.3],
    )
    msg = decode(body, 2, 2, WORKSPACE)
    assert msg.poses[0, :3, :3] == pytest.approx(np.diag([-1.0, -1.0, 1.0]), abs=1e-12)
    assert msg.poses[1, :3, :3] == pytest.approx(np.eye(3), abs=1e-12)
    assert msg.gripper.tolist() == [1.0, 0.0]


# hypothesis: structurally valid JSON datagrams whose values are hostile
_HOSTILE_SCALARS = st.sampled_from(
    [
        1e300,
        -1e300,
        1e200,
        1e-200,
        2**62,
        2**63,
        -(2**63) - 1,
        10**400,
        -(10**400),
        float("nan"),
        float("inf"),
        float("-inf"),
        0,
        -0.0,
        1,
        True,
        False,
        None,
        "1",
        "Infinity",
        1.5,
        -2.0,
    ]
)
_NUMBER = st.one_of(
    _HOSTILE_SCALARS,
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.floats(-3, 3),
)
_JUNK = st.recursive(
    st.one_of(_NUMBER, st.text(max_size=4)),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=5), inner, max_size=3),
    max_leaves=12,
)


@st.composite
def _rotation(draw) -> np.ndarray:
    q = np.array(draw(st.lists(st.floats(-1, 1), min_size=4, max_size=4)))
    q = q / np.linalg.norm(q) if np.linalg.norm(q) > 1e-3 else np.array([1.0, 0, 0, 0])
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


@st.composite
def _hostile_pose(draw, k: int) -> object:
    """A pose near arm ``k``'s workspace boundary, in one of the wire forms, maybe with one value poisoned."""
    xyz = WORKSPACE.centers[k] + np.array(draw(st.lists(st.floats(-1.5, 1.5), min_size=3, max_size=3)))
    form = draw(st.sampled_from(["wxyz", "xyzw", "rows", "flat", "junk"]))
    if form == "junk":
        return draw(_JUNK)
    if form in ("wxyz", "xyzw"):
        quat = np.array(draw(st.lists(st.floats(-1, 1), min_size=4, max_size=4)))
        quat *= draw(st.sampled_from([1.0, 1.0, 1e200, 1e-200, 0.95, 1.2, 0.5, 2.0])) / max(np.linalg.norm(quat), 1e-6)
        value: list = [xyz.tolist(), quat.tolist()]
        if draw(st.booleans()):
            part = draw(st.integers(0, 1))
            value[part][draw(st.integers(0, len(value[part]) - 1))] = draw(_NUMBER)
        return {"xyz": value[0], form: value[1]}
    pose = np.eye(4)
    pose[:3, :3] = draw(_rotation()) * draw(st.sampled_from([1.0, 1.0, 1.0, 1.01, -1.0]))
    pose[:3, 3] = xyz
    flat: list = pose.reshape(-1).tolist()
    if draw(st.booleans()):
        flat[draw(st.integers(0, 15))] = draw(_NUMBER)
    return [flat[4 * r : 4 * r + 4] for r in range(4)] if form == "rows" else flat


@st.composite
def _hostile_datagram(draw) -> bytes:
    msg: dict = {
        "seq": draw(st.one_of(st.integers(0, 2**40), _NUMBER)),
        "t": draw(st.one_of(st.floats(0, 1e5), _NUMBER, st.floats(-2e10, 2e10))),
        "poses": [draw(_hostile_pose(0)), draw(_hostile_pose(1))],
    }
    if draw(st.integers(0, 9)) == 0:
        msg["poses"] = draw(st.one_of(_JUNK, st.lists(_hostile_pose(0), max_size=3)))
    if draw(st.booleans()):
        msg["gripper"] = draw(
            st.one_of(
                st.lists(st.floats(-1, 2), min_size=2, max_size=2), st.lists(_NUMBER, min_size=2, max_size=2), _JUNK
            )
        )
    if draw(st.integers(0, 9)) == 0:
        msg["v"] = draw(st.one_of(_NUMBER, st.just(1)))
    if draw(st.integers(0, 9)) == 0:
        msg[draw(st.text(max_size=4))] = draw(_JUNK)
    return json.dumps(msg).encode()  # NaN/Infinity become the JSON tokens Python's parser accepts


def _decode_outcome(body: bytes) -> str:
    """'accepted' after checking every property of an accepted datagram, else the DatagramError kind."""
    try:
        msg = decode(body, 2, 2, WORKSPACE)
    except DatagramError as err:
        assert err.kind in DECODE_KINDS, err.kind
        return err.kind
    assert msg.poses.shape == (2, 4, 4) and np.isfinite(msg.poses).all()
    assert msg.poses[:, 3].tolist() == [[0, 0, 0, 1]] * 2
    for pose in msg.poses:
        rot = pose[:3, :3]
        assert np.abs(rot.T @ rot - np.eye(3)).max() <= ORTHONORMAL_TOL and np.linalg.det(rot) > 0
    assert (np.linalg.norm(msg.poses[:, :3, 3] - WORKSPACE.centers, axis=1) <= WORKSPACE.radii).all()
    assert type(msg.seq) is int and -(2**63) < msg.seq < 2**63
    assert np.isfinite(msg.t) and abs(msg.t) <= MAX_ABS_STAMP_S
    assert msg.gripper is None or (msg.gripper.shape == (2,) and (msg.gripper >= 0).all() and (msg.gripper <= 1).all())
    return "accepted"


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_hostile_datagram())
def test_hostile_datagrams_decode_to_a_physical_pose_or_a_known_drop_kind(body: bytes) -> None:
    _decode_outcome(body)


@pytest.mark.slow
@settings(max_examples=5000, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(_hostile_datagram())
def test_hostile_datagrams_decode_to_a_physical_pose_or_a_known_drop_kind_many(body: bytes) -> None:
    _decode_outcome(body)


def test_the_hostile_strategy_reaches_every_outcome() -> None:
    """The property above is not vacuous: its datagrams are accepted as well as dropped for every reason."""
    seen: set[str] = set()
    wanted = set(DECODE_KINDS) - {"oversize"} | {"accepted"}  # JSON of a few poses is never 64 kB

    at_bases = np.stack([np.eye(4)] * 2)
    at_bases[:, :3, 3] = WORKSPACE.centers
    rare = encode(1, 0.5, at_bases, np.array([7.0, 0.5]))  # valid poses are rare in the mix: bad gripper once

    @settings(
        max_examples=3000,
        deadline=None,
        database=None,
        derandomize=True,
        phases=[Phase.explicit, Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @given(_hostile_datagram())
    @example(rare)
    def collect(body: bytes) -> None:
        seen.add(_decode_outcome(body))

    collect()
    assert seen >= wanted, f"never reached: {sorted(wanted - seen)}"


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_arbitrary_bytes_never_raise_anything_else(data: bytes) -> None:
    body, _ = split_mac(data)
    with pytest.raises(DatagramError) as info:  # random bytes are never a valid two-pose datagram
        decode(body, 2, 2, WORKSPACE)
    assert info.value.kind in DECODE_KINDS


# ---- sequencing: poison seq/t, sender restarts, re-synchronization ------------------------------------------
class _Sender:
    """Valid datagrams of a sender whose clock runs with the receiver's; ``arrival`` is what the receiver sees."""

    def __init__(
        self,
        source: PoseStreamSource,
        seq: int = 1000,
        t: float = 50.0,
        arrival: float = 10.0,
        secret: bytes | None = None,
    ) -> None:
        self.source, self.seq, self.t, self.arrival, self.secret = source, seq, t, arrival, secret
        self.poses = np.stack([_pose(0.1), _pose(0.2)])

    def valid(self, dt: float = 1 / 30) -> None:
        self.seq, self.t, self.arrival = self.seq + 1, self.t + dt, self.arrival + dt
        self.send(self.seq, self.t)

    def send(self, seq: int, t: float, dt: float = 0.0) -> None:
        self.arrival += dt
        self.source.handle(encode(seq, t, self.poses, secret=self.secret), self.arrival)


def _offline(**kwargs) -> PoseStreamSource:
    """A receiver fed through ``handle`` with chosen arrival times (the socket path is tested above and below)."""
    source = PoseStreamSource(**{"robot": "aloha", **kwargs})
    source.context = _context()
    source._num_poses, source._num_grippers = 2, 2
    source._sender_workspace = source.workspace = WORKSPACE
    return source


def _balanced(source: PoseStreamSource) -> None:
    stats = source.stats
    assert set(STAT_KEYS) <= set(stats)
    dropped = sum(v for k, v in stats.items() if k.startswith("dropped_"))
    assert stats["received"] == stats["accepted"] + dropped + stats["errors"]
    assert stats["errors"] == 0


def _stamps_stay_usable(samples: list) -> None:
    """What the pipeline does with them: map onto its clock; the follower then needs strictly increasing stamps."""
    mapper = ClockMapper()
    mapped = np.array([mapper.map(s.t, s.t_arrival) for s in samples])
    assert np.all(np.diff(mapped) > 0)
    # never past the arrival, but for samples that share one (a microsecond each, ties are broken in order);
    # plus the float resolution of 9e9 s stamps
    arrivals = np.array([s.t_arrival for s in samples])
    ties = np.array([np.sum(arrivals[:i] >= a) for i, a in enumerate(arrivals)])
    assert np.all(mapped <= arrivals + ClockMapper.MIN_STEP_S * ties + 1e-6)
    assert np.all(np.array([s.t_arrival for s in samples]) - mapped < 1.0)  # no sample mapped a second late


@pytest.mark.parametrize(
    ("seq", "t", "kind"),
    [
        (2**62, None, "implausible_seq"),
        (None, 1e300, "implausible_time"),
        (None, 1e9, "implausible_time"),
        (None, -1e9, "implausible_time"),
        (10**12, 1e6, "implausible_time"),
        (None, 40.0, "implausible_time"),
    ],
)
def test_one_poisoned_stamp_does_not_silence_the_stream(seq: int | None, t: float | None, kind: str) -> None:
    source = _offline()
    sender = _Sender(source)
    for _ in range(5):
        sender.valid()
    sender.send(seq if seq is not None else sender.seq + 1, t if t is not None else sender.t + 0.01)
    for _ in range(20):
        sender.valid()
    samples = source.poll(0.0)
    assert len(samples) == 25 and source.stats[f"dropped_{kind}"] == 1 and source.stats["resyncs"] == 0
    _balanced(source)
    _stamps_stay_usable(samples)


def test_poison_as_the_first_datagram_is_left_behind_after_resync_count_valid_ones() -> None:
    source = _offline()
    sender = _Sender(source)
    sender.send(2**62, 9e9)  # accepted: nothing to compare it with
    for _ in range(10):
        sender.valid()
    samples = source.poll(0.0)
    assert source.stats["resyncs"] == 1 and len(samples) == 1 + 10 - (RESYNC_COUNT - 1)
    assert [s.seq for s in samples[1:]] == list(range(1001 + RESYNC_COUNT - 1, 1011))
    _stamps_stay_usable(samples)  # the handed-on stamps continue past the poison's
    _balanced(source)


@pytest.mark.parametrize(("restart_seq", "restart_t"), [(0, 0.0), (10**15, 1e7), (500, 49.0), (5000, 3.0)])
def test_a_restarted_sender_is_followed_again_after_resync_count_datagrams(restart_seq: int, restart_t: float) -> None:
    source = _offline()
    sender = _Sender(source)
    for _ in range(30):
        sender.valid()
    sender.seq, sender.t = restart_seq, restart_t  # no gap: the new process streams at once
    for _ in range(10):
        sender.valid()
    samples = source.poll(0.0)
    assert source.stats["resyncs"] == 1 and len(samples) == 30 + 10 - (RESYNC_COUNT - 1)
    assert samples[-1].seq == restart_seq + 10
    # the new track continues the handed-on timeline: one period after the last old sample per period elapsed
    assert samples[30].t - samples[29].t == pytest.approx(RESYNC_COUNT / 30)
    assert np.diff([s.t for s in samples[30:]]) == pytest.approx(1 / 30)
    _stamps_stay_usable(samples)
    _balanced(source)


def test_after_a_gap_the_first_valid_datagram_restarts_the_stream() -> None:
    source = _offline()
    sender = _Sender(source)
    for _ in range(5):
        sender.valid()
    sender.seq, sender.t = 0, 0.0
    sender.arrival += RESYNC_GAP_S + 0.1
    sender.valid()
    sender.valid()
    samples = source.poll(0.0)
    assert len(samples) == 7 and source.stats["resyncs"] == 1 and samples[-1].seq == 2
    _stamps_stay_usable(samples)


def test_poison_and_valid_interleaved_never_resync_to_the_poison() -> None:
    source = _offline()
    sender = _Sender(source)
    sender.valid()
    for k in range(50):
        sender.send(2**62 + k, 9e9 + k, dt=0.001)  # a consistent poison stream, interleaved with the real one
        sender.valid()
    assert source.stats["resyncs"] == 0 and source.stats["accepted"] == 51
    assert source.stats["dropped_implausible_time"] == 50
    _balanced(source)


def test_authenticated_streams_never_resync_backwards_so_captured_datagrams_stay_replays() -> None:
    source = _offline(host="0.0.0.0", secret=SECRET)
    sender = _Sender(source, secret=SECRET)
    captured = []
    for _ in range(10):
        sender.valid()
        captured.append((sender.seq, sender.t))
    sender.arrival += 2 * RESYNC_GAP_S  # the operator pauses; an attacker replays what it captured
    for seq, t in captured:
        sender.send(seq, t, dt=1 / 30)
    sender.seq, sender.t = 0, 0.0  # a counter restarted backwards is not accepted either
    for _ in range(5):
        sender.valid()
    assert source.stats["accepted"] == 10 and source.stats["resyncs"] == 0
    assert source.stats["dropped_replayed"] == 10 and source.stats["dropped_implausible_time"] == 5
    sender.seq, sender.t = 10**9, 0.0  # a sender restarted with the documented microsecond seq: followed again,
    for _ in range(5):  # at once, as nothing was accepted for over RESYNC_GAP_S
        sender.valid()
    assert source.stats["resyncs"] == 1 and source.stats["accepted"] == 10 + 5
    _balanced(source)


def test_replays_and_reordering_are_counted_as_before() -> None:
    source = _offline()
    sender = _Sender(source)
    for _ in range(5):
        sender.valid()
    sender.send(sender.seq, sender.t, dt=0.001)  # replay of the last one
    sender.send(sender.seq - 1, sender.t - 1 / 30, dt=0.001)  # replay of an older one
    sender.send(sender.seq + 1, sender.t - 0.01, dt=0.001)  # newer seq, older stamp
    sender.valid()
    assert source.stats["dropped_replayed"] == 2 and source.stats["dropped_out_of_order"] == 1
    assert source.stats["accepted"] == 6 and source.stats["resyncs"] == 0
    _balanced(source)


def test_poison_over_udp_then_valid_datagrams_are_accepted(receiver) -> None:
    source = receiver()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    poses = np.stack([_pose(0.1), _pose(0.2)])
    t0 = time.perf_counter()
    send = lambda seq, t: sock.sendto(encode(seq, t, poses), source.address)  # noqa: E731
    send(1, time.perf_counter() - t0)
    send(2**62, time.perf_counter() - t0)  # issue 17 item 3: seq 2**62 ...
    send(2, 1e300)  # ... or t 1e300 silenced everything after
    send(3, 1e9)
    for k in range(4, 10):
        send(k, time.perf_counter() - t0)
    _wait_counted(source, 10)
    samples = _collect(source, 7)
    sock.close()
    assert [s.seq for s in samples] == [1, 4, 5, 6, 7, 8, 9]
    assert source.stats["dropped_implausible_seq"] == 1 and source.stats["dropped_implausible_time"] == 2
    _balanced(source)


def test_out_of_workspace_is_checked_in_the_robot_frame(receiver) -> None:
    """The sender's frame may be offset from the robot's: the bound applies where the robot is."""
    offset = np.eye(4)
    offset[:3, 3] = [0.0, 5.0, 0.0]  # sender origin 5 m away from the robot base
    source = receiver(base_from_sender=offset)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    near_robot = np.stack([_pose(0.1), _pose(0.2)])
    in_sender = near_robot.copy()
    in_sender[:, 1, 3] -= 5.0
    sock.sendto(encode(1, 0.0, near_robot), source.address)  # 5 m from the robot once mapped: rejected
    sock.sendto(encode(2, 0.01, in_sender), source.address)  # at the robot once mapped: accepted
    _wait_counted(source, 2)
    samples = _collect(source, 1)
    sock.close()
    assert source.stats["dropped_out_of_workspace"] == 1 and [s.seq for s in samples] == [2]
    assert samples[0].poses == pytest.approx(near_robot)


def test_workspace_config_is_validated_and_used() -> None:
    with pytest.raises(SourceConfigError, match="workspace_radius_m"):
        PoseStreamSource(workspace_radius_m=0.0)
    with pytest.raises(SourceConfigError, match="workspace_margin_m"):
        PoseStreamSource(workspace_margin_m=float("nan"))
    with pytest.raises(SourceConfigError, match="max_datagram"):
        PoseStreamSource(max_datagram=0)
    source = PoseStreamSource(port=0, robot="aloha", workspace_radius_m=0.5)
    source.open(_context())
    try:
        assert source.workspace.radii.tolist() == [0.5, 0.5]
        assert source.workspace.centers == pytest.approx(WORKSPACE.centers)
        assert source.describe()["workspace_radius_m"] == [0.5, 0.5]
    finally:
        source.close()
    default = PoseStreamSource(port=0)  # robot from the action layout: the default bound is reach + margin
    default.open(_context())
    try:
        assert default.workspace.radii == pytest.approx(WORKSPACE.radii)
    finally:
        default.close()
