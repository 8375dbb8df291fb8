"""LeRobot's real ``phone`` teleoperator as a source: the Android path end to end without a phone.

The device is LeRobot's ``Phone`` (Android: the ``teleop`` package's FastAPI WebXR server feeding
``AndroidPhone``'s callback, calibration and ``get_action()``). Instead of a phone and a socket, the test
talks to that server's own WebSocket route in process (Starlette's test client) with the JSON messages the
``teleop`` page sends, so every step from the message to the pose target is the real code: teleop's frame
conversion and jump guard, LeRobot's calibration and axis mapping, our clutch, gripper and IK.
"""

from __future__ import annotations

import contextlib
import json
import time
from collections.abc import Iterator

import numpy as np
import pytest

from tests.sources.webxr_helpers import HOME_TCP, ROBOT, HomeScene, context
from uttg_collect.pipeline.source_factory import build_source
from uttg_collect.sources.base import EpisodeContext, Sample, SourceConfigError
from uttg_collect.sources.configs import LeaderSourceConfig, PhoneOptions
from uttg_collect.sources.phone import PhoneMapper, PhoneSource


class AndroidSession:
    """A real ``Phone(phone_os=android)`` whose teleop server is driven in process, like a phone would."""

    def __init__(self) -> None:
        from lerobot.teleoperators.phone import Phone, PhoneConfig
        from lerobot.teleoperators.phone.config_phone import PhoneOS
        from starlette.testclient import TestClient
        from teleop import Teleop

        self.phone = Phone(PhoneConfig(phone_os=PhoneOS.ANDROID))
        impl = self.phone._phone_impl
        server = Teleop(host="127.0.0.1", port=0)  # never run: its app is served by the test client
        impl._teleop = server  # what AndroidPhone.connect() does, minus the 0.0.0.0 listener thread
        server.subscribe(impl._android_callback)
        self._client = TestClient(server._Teleop__app)  # type: ignore[attr-defined]
        self._stack = contextlib.ExitStack()
        self._stack.enter_context(self._client)
        self.ws = self._stack.enter_context(self._client.websocket_connect("/ws"))
        self.p = np.zeros(3)
        self.send(move=True)
        impl.calibrate()  # returns at once: the page's first "move" message is the capture trigger

    def send(self, move: bool, a: bool = False, b: bool = False, settle: float = 0.01) -> None:
        """One teleop page message at the phone's current WebXR position (x right, y up, z back)."""
        data = {
            "move": move,
            "position": dict(zip("xyz", map(float, self.p), strict=True)),
            "orientation": {"w": 1.0, "x": 0.0, "y": 0.0, "z": 0.0},
            "scale": 1.0,
            "reservedButtonA": a,
            "reservedButtonB": b,
        }
        self.ws.send_text(json.dumps({"type": "pose", "data": data}))
        time.sleep(settle)

    def glide(self, step: np.ndarray, n: int, move: bool = True, **kw) -> None:
        """Move the phone by ``n`` small steps (below teleop's 5 cm jump guard)."""
        for _ in range(n):
            self.p = self.p + step
            self.send(move, **kw)

    def close(self) -> None:
        self._stack.close()


@pytest.fixture
def session() -> Iterator[AndroidSession]:
    s = AndroidSession()
    yield s
    s.close()


def _open(session: AndroidSession, **options) -> PhoneSource:
    config = LeaderSourceConfig(teleop=session.phone.config, rate_hz=100.0, phone=PhoneOptions(**options))
    source = build_source(config, "aloha")
    assert isinstance(source, PhoneSource)
    source.teleop = session.phone  # connected already: open() polls it as LeRobot would
    source.open(context())
    source.start_episode(EpisodeContext(0, 0, HomeScene()))
    return source


def _latest(source: PhoneSource, readings: int = 8, timeout: float = 5.0) -> Sample:
    """The newest sample after ``readings`` more readings of the phone (the poll thread runs at 100 Hz)."""
    target, deadline = source.stats["readings"] + readings, time.monotonic() + timeout
    while source.stats["readings"] < target and time.monotonic() < deadline:
        time.sleep(0.01)
    samples = source.poll(0.0)
    assert samples, f"no samples; stats {source.stats}"
    return samples[-1]


def test_phone_motion_moves_the_chosen_arm_by_lerobots_axes(session: AndroidSession) -> None:
    from lerobot.teleoperators.phone.phone_processor import MapPhoneActionToRobotAction

    source = _open(session, arm="left", scale=0.5)
    try:
        _latest(source)  # the episode's first reading anchors the clutch
        session.glide(np.array([0.0, 0.0, -0.01]), 8)  # 8 cm ahead of the operator, enabled
        sample = _latest(source)
        lerobot = MapPhoneActionToRobotAction(platform=session.phone.config.phone_os).action(
            dict(session.phone.get_action())
        )
    finally:
        source.close()
    expected = 0.5 * np.array([lerobot["target_x"], lerobot["target_y"], lerobot["target_z"]])
    assert np.linalg.norm(expected) == pytest.approx(0.04, abs=1e-6)  # LeRobot saw the 8 cm, we scale it
    assert sample.poses is not None and sample.poses.shape == (2, 4, 4)
    np.testing.assert_allclose(sample.poses[0, :3, 3] - HOME_TCP[0, :3, 3], expected, atol=1e-9)
    np.testing.assert_allclose(sample.poses[0, :3, :3], HOME_TCP[0, :3, :3], atol=1e-9)  # no turn: none
    np.testing.assert_allclose(sample.poses[1], HOME_TCP[1], atol=1e-12)  # the right arm holds
    assert sample.t <= sample.t_arrival and source.describe()["stamps"] == "arrival"


def test_release_move_and_re_engage_never_jumps(session: AndroidSession) -> None:
    source = _open(session)
    try:
        _latest(source)
        session.glide(np.array([0.01, 0.0, 0.0]), 5)
        held = _latest(source).poses
        session.glide(np.array([0.0, 0.01, 0.0]), 6, move=False)  # ratchet: released, phone repositioned
        released = _latest(source).poses
        # engage again where the phone now is; teleop's own jump guard eats the first message after the move
        session.glide(np.array([0.0, 0.0, 0.0]), 2)
        engaged = _latest(source).poses
        session.glide(np.array([0.01, 0.0, 0.0]), 3)
        moved = _latest(source).poses
    finally:
        source.close()
    assert held is not None and released is not None and engaged is not None and moved is not None
    np.testing.assert_allclose(released, held, atol=1e-12)
    np.testing.assert_allclose(engaged, held, atol=1e-9)
    step = np.linalg.norm(moved[1, :3, 3] - held[1, :3, 3])
    assert step == pytest.approx(0.03, abs=1e-6)  # the same 3 cm the phone moved after engaging


def test_button_b_opens_and_a_closes_the_gripper_at_its_speed(session: AndroidSession) -> None:
    source = _open(session, gripper_speed=1.0)
    try:
        start = _latest(source).gripper
        session.glide(np.zeros(3), 1, b=True)
        time.sleep(0.3)
        session.glide(np.zeros(3), 1)
        opened = _latest(source).gripper
        session.glide(np.zeros(3), 1, a=True)
        time.sleep(0.6)
        session.glide(np.zeros(3), 1)
        closed = _latest(source).gripper
    finally:
        source.close()
    assert start is not None and opened is not None and closed is not None
    right = 1  # grippers come in the robot's arm order: left, right
    rise = opened[right] - start[right]
    assert 0.2 < rise < 0.5  # ~0.3 s of button B at 1 opening/s (the poll thread's timing is loose)
    assert closed[right] == 0.0  # 0.6 s of button A closes it fully, and no further
    assert closed[1 - right] == start[1 - right]


def test_targets_go_through_placo_ik(session: AndroidSession) -> None:
    from uttg_collect.kinematics.fk import ForwardKinematics
    from uttg_collect.kinematics.ik import PoseIK
    from uttg_collect.kinematics.pose_stream import solve_pose_stream

    source = _open(session)
    samples: list[Sample] = []
    try:
        samples.append(_latest(source))
        for _ in range(6):
            session.glide(np.array([0.0, 0.005, -0.005]), 2)
            samples += source.poll(0.0)
        time.sleep(0.6)  # the phone held still: IK converges onto the last target
        samples += source.poll(0.0)
    finally:
        source.close()
    assert len(samples) > 20 and all(b.t > a.t for a, b in zip(samples, samples[1:], strict=False))
    t = np.array([s.t for s in samples])
    poses = np.stack([s.poses for s in samples])
    grip = np.stack([s.gripper for s in samples])
    sol = solve_pose_stream(PoseIK(ROBOT, dt=0.01), t, poses, grip, ROBOT.home_action)
    reached = ForwardKinematics(ROBOT).from_action(sol.action[-1])
    assert np.linalg.norm(reached[1, :3, 3] - poses[-1, 1, :3, 3]) < 1e-3
    assert np.linalg.norm(poses[-1, 1, :3, 3] - HOME_TCP[1, :3, 3]) == pytest.approx(0.06 * 2**0.5, abs=1e-6)


def test_bad_phone_options_are_refused() -> None:
    from lerobot.teleoperators.phone.config_phone import PhoneOS

    with pytest.raises(SourceConfigError, match="arm"):
        PhoneMapper(PhoneOS.ANDROID, arm="middle")
    with pytest.raises(SourceConfigError, match="scale"):
        PhoneMapper(PhoneOS.ANDROID, scale=0.0)
    with pytest.raises(SourceConfigError, match="gripper_speed"):
        PhoneMapper(PhoneOS.ANDROID, gripper_speed=-1.0)


def test_an_empty_reading_counts_as_no_pose() -> None:
    from lerobot.teleoperators.phone.config_phone import PhoneOS

    mapper = PhoneMapper(PhoneOS.IOS)
    mapper.start(HOME_TCP, np.ones(2))
    assert mapper.map({}, 0.0) == "no_pose"  # LeRobot's get_action() before calibration


def test_uttg_record_flags_build_the_phone_source() -> None:
    from uttg_collect.cli.record import parse_config

    config = parse_config(
        [
            "--source.type",
            "leader",
            "--source.teleop.type",
            "phone",
            "--source.teleop.phone_os",
            "android",
            "--source.phone.arm",
            "left",
            "--source.phone.scale",
            "0.5",
        ]  # fmt: skip
    )
    source = build_source(config.source, "aloha")
    assert isinstance(source, PhoneSource) and source.kind == "poses"
    assert (source.phone.arm, source.phone.scale) == ("left", 0.5)
    assert source.describe()["stamps"] == "arrival"
