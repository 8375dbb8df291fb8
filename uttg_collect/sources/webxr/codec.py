"""What the WebXR page sends, validated like the UDP pose codec: any text or bytes either decode to a message or
raise :class:`MessageError` whose ``kind`` is the source's drop counter ``dropped_<kind>``.

Page -> server (one JSON object per WebSocket text message; device times in milliseconds on the page's
``performance.now()`` clock, which is the clock of ``XRFrame`` times)::

    {"type": "pose", "seq": 17, "t": 12345.678, "device": "controllers",
     "inputs": [{"hand": "left", "p": [x, y, z], "q": [x, y, z, w], "clutch": true, "grip": 0.8},
                {"hand": "right", "p": [...], "q": [...], "clutch": false, "pinch_m": 0.031}]}
    {"type": "pong", "id": 4, "t1": 12345.1, "t2": 12345.2}       # answer to the server's ping
    {"type": "hello", "device": "phone", "ua": "..."}              # once per connection, informative

``p``/``q`` are the device pose in the XR reference space (metres, unit quaternion x, y, z, w); ``grip`` is the
gripper opening 0 (closed) .. 1 (open) from a trigger or slider, ``pinch_m`` the thumb-tip to index-tip distance
of a tracked hand (the source maps it to an opening). At most two inputs, each hand at most once.

Drop kinds: ``binary`` (a binary frame), ``oversize``, ``malformed`` (not JSON, wrong schema or types,
booleans as numbers), ``non_finite``, ``out_of_workspace`` (a coordinate beyond 100 m), ``bad_rotation``
(quaternion norm outside 0.9..1.1), ``bad_gripper``, ``implausible_seq``, ``implausible_time``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from uttg_collect.errors import UttgError
from uttg_collect.sources.pose_codec import GRIPPER_SLACK, DatagramError, parse_pose

#: the largest message the page sends is ~600 bytes; anything much larger is not the page
MAX_MESSAGE_BYTES = 8192
#: device stamps beyond this [ms] (~31 years of ``performance.now()``) are no page clock
MAX_DEVICE_MS = 1e12
#: ``seq`` must stay an exact JavaScript integer
MAX_SEQ = 2**53
#: a thumb-index distance beyond this [m] is not a hand
MAX_PINCH_M = 0.5
HANDS = ("left", "right", "none")
DEVICES = ("phone", "controllers", "hands", "pointer", "test")
DECODE_KINDS = (
    "binary",
    "oversize",
    "malformed",
    "non_finite",
    "out_of_workspace",
    "bad_rotation",
    "bad_gripper",
    "implausible_seq",
    "implausible_time",
)


class MessageError(UttgError, ValueError):
    """A WebSocket message that is not a valid page message; ``kind`` is the drop counter it goes to."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


@dataclass(frozen=True)
class InputPose:
    """One tracked input: ``pose`` (4, 4) in the XR reference space."""

    hand: str
    pose: np.ndarray
    clutch: bool
    grip: float | None
    pinch_m: float | None


@dataclass(frozen=True)
class PoseMessage:
    seq: int
    t: float  # device time [s]
    device: str
    inputs: tuple[InputPose, ...]


@dataclass(frozen=True)
class PongMessage:
    id: int
    t1: float  # device time the ping arrived [s]
    t2: float  # device time the pong left [s]


@dataclass(frozen=True)
class HelloMessage:
    device: str
    user_agent: str


Message = PoseMessage | PongMessage | HelloMessage


def _number(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MessageError("malformed", f"{what} must be a number, got {type(value).__name__}")
    try:
        x = float(value)
    except OverflowError:
        raise MessageError("non_finite", f"{what} does not fit a double") from None
    if not math.isfinite(x):
        raise MessageError("non_finite", f"{what} is NaN or infinite")
    return x


def _device_ms(value: object, what: str) -> float:
    ms = _number(value, what)
    if not 0.0 <= ms <= MAX_DEVICE_MS:
        raise MessageError("implausible_time", f"{what} = {ms:.6g} ms is no performance.now() reading")
    return ms / 1000.0


def _integer(value: object, what: str) -> int:
    if type(value) is not int:
        raise MessageError("malformed", f"{what} must be an integer")
    if not 0 <= value < MAX_SEQ:
        raise MessageError("implausible_seq", f"{what} must be 0 .. 2**53, got {value.bit_length()} bits")
    return value


def _label(value: object, allowed: tuple[str, ...], what: str) -> str:
    if type(value) is not str or value not in allowed:
        raise MessageError("malformed", f"{what} must be one of {allowed}")
    return value


def _input(raw: object) -> InputPose:
    if type(raw) is not dict:
        raise MessageError("malformed", "each input must be an object")
    hand = _label(raw.get("hand"), HANDS, "input 'hand'")
    try:
        pose = parse_pose({"xyz": raw.get("p"), "xyzw": raw.get("q")})
    except DatagramError as err:
        raise MessageError(err.kind, str(err)) from None
    clutch = raw.get("clutch", False)
    if type(clutch) is not bool:
        raise MessageError("malformed", "input 'clutch' must be true or false")
    grip = raw.get("grip")
    if grip is not None:
        grip = _number(grip, "input 'grip'")
        if not -GRIPPER_SLACK <= grip <= 1.0 + GRIPPER_SLACK:
            raise MessageError("bad_gripper", f"input 'grip' {grip:.3g} is far outside 0 (closed) .. 1 (open)")
        grip = min(1.0, max(0.0, grip))
    pinch = raw.get("pinch_m")
    if pinch is not None:
        pinch = _number(pinch, "input 'pinch_m'")
        if not 0.0 <= pinch <= MAX_PINCH_M:
            raise MessageError("bad_gripper", f"input 'pinch_m' {pinch:.3g} m is no thumb-index distance")
    return InputPose(hand, pose, clutch, grip, pinch)


def decode(data: str | bytes, max_bytes: int = MAX_MESSAGE_BYTES) -> Message:
    """Parse and validate one WebSocket message; raises :class:`MessageError` (nothing else, for any input)."""
    if isinstance(data, (bytes, bytearray, memoryview)):
        raise MessageError("binary", "the page sends text messages only")
    if len(data) > max_bytes or len(data.encode("utf-8", "surrogatepass")) > max_bytes:
        raise MessageError("oversize", f"message of {len(data)} characters exceeds {max_bytes} bytes")
    try:
        msg = json.loads(data)
    except ValueError as err:
        raise MessageError("malformed", f"not JSON: {err}") from None
    except RecursionError:
        raise MessageError("malformed", "JSON nested too deeply") from None
    if type(msg) is not dict:
        raise MessageError("malformed", "a message is a JSON object")
    kind = msg.get("type")
    if kind == "pose":
        return _pose(msg)
    if kind == "pong":
        t1, t2 = _device_ms(msg.get("t1"), "pong 't1'"), _device_ms(msg.get("t2"), "pong 't2'")
        return PongMessage(_integer(msg.get("id"), "pong 'id'"), t1, t2)
    if kind == "hello":
        device = _label(msg.get("device"), DEVICES, "hello 'device'")
        ua = msg.get("ua", "")
        if type(ua) is not str or len(ua) > 512:
            raise MessageError("malformed", "hello 'ua' must be a string of at most 512 characters")
        return HelloMessage(device, ua)
    raise MessageError("malformed", f"unknown message type {kind!r}; expected pose, pong or hello")


def _pose(msg: dict) -> PoseMessage:
    seq = _integer(msg.get("seq"), "pose 'seq'")
    t = _device_ms(msg.get("t"), "pose 't'")
    device = _label(msg.get("device"), DEVICES, "pose 'device'")
    raw_inputs = msg.get("inputs")
    if type(raw_inputs) is not list or not 1 <= len(raw_inputs) <= 2:
        raise MessageError("malformed", "pose 'inputs' must list 1 or 2 inputs")
    inputs = tuple(_input(r) for r in raw_inputs)
    hands = [i.hand for i in inputs]
    if len(set(hands)) != len(hands):
        raise MessageError("malformed", f"pose 'inputs' name a hand twice: {hands}")
    return PoseMessage(seq, t, device, inputs)
