"""The pose-stream datagram: one UDP datagram = one JSON object, optionally authenticated with HMAC-SHA256.

Body (UTF-8 JSON object)::

    {"v": 1,                     # schema version
     "seq": 1734012345000123,     # integer, strictly increasing per sender (use e.g. microseconds since the epoch)
     "t": 12.345,                 # sender time stamp [s], any clock, increasing
     "poses": [POSE, ...],        # one per robot end effector, in the robot's order (ALOHA: left, right)
     "gripper": [0.0, 1.0]}       # optional: one value per gripper, 0 = closed .. 1 = open (a number for one)

``POSE`` is either a 4x4 homogeneous matrix (nested rows, or 16 numbers row-major) or an object
``{"xyz": [x, y, z], "wxyz": [w, x, y, z]}`` (or ``"xyzw": [x, y, z, w]``), in metres, in the frame the
receiver is configured to map to the robot base frame.

Authenticated datagram: ``body + b"\\n" + hex(HMAC-SHA256(secret, body))`` (64 lowercase hex digits after the
last newline). A receiver bound to a non-loopback address requires it; replay protection comes from ``seq``.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import math
from dataclasses import dataclass

import numpy as np

SCHEMA_VERSION = 1
MAC_HEX_LEN = 64
ORTHONORMAL_TOL = 1e-3


class DatagramError(ValueError):
    """A datagram that is not a valid pose sample; ``kind`` is the drop counter it goes to."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


@dataclass(frozen=True)
class PoseDatagram:
    seq: int
    t: float
    poses: np.ndarray  # (E, 4, 4)
    gripper: np.ndarray | None  # (G,)


def sign(body: bytes, secret: bytes) -> bytes:
    """The authenticated datagram for ``body``."""
    return body + b"\n" + hmac.new(secret, body, hashlib.sha256).hexdigest().encode("ascii")


def encode(seq: int, t: float, poses: np.ndarray, gripper: np.ndarray | None = None,
           secret: bytes | None = None) -> bytes:
    """A datagram for ``poses`` ``(E, 4, 4)`` (rows as nested lists) and optional ``gripper`` ``(G,)``."""
    body = {"v": SCHEMA_VERSION, "seq": int(seq), "t": float(t),
            "poses": [np.asarray(p, dtype=float).tolist() for p in np.asarray(poses).reshape(-1, 4, 4)]}
    if gripper is not None:
        body["gripper"] = np.asarray(gripper, dtype=float).reshape(-1).tolist()
    raw = json.dumps(body, separators=(",", ":")).encode("utf-8")
    return sign(raw, secret) if secret is not None else raw


def split_mac(datagram: bytes) -> tuple[bytes, bytes | None]:
    """``(body, mac)``; ``mac`` is None when the datagram carries none."""
    body, sep, tail = datagram.rpartition(b"\n")
    if sep and len(tail) == MAC_HEX_LEN and all(c in b"0123456789abcdef" for c in tail):
        return body, tail
    return datagram, None


def verify(body: bytes, mac: bytes | None, secret: bytes) -> bool:
    if mac is None:
        return False
    expected = hmac.new(secret, body, hashlib.sha256).hexdigest().encode("ascii")
    return hmac.compare_digest(expected, mac)


def _quat_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not n > 1e-9:
        raise DatagramError("malformed", "quaternion has zero norm")
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _numbers(value: object, n: int, what: str) -> list[float]:
    if not isinstance(value, list) or len(value) != n:
        raise DatagramError("malformed", f"{what} must be a list of {n} numbers")
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise DatagramError("malformed", f"{what} must be a list of {n} numbers")
    out = [float(v) for v in value]
    if not all(math.isfinite(v) for v in out):
        raise DatagramError("malformed", f"{what} contains NaN or inf")
    return out


def parse_pose(value: object) -> np.ndarray:
    """One ``POSE`` (see module docstring) as a validated 4x4 array."""
    pose = np.eye(4)
    if isinstance(value, dict):
        pose[:3, 3] = _numbers(value.get("xyz"), 3, "pose xyz")
        if "wxyz" in value:
            w, x, y, z = _numbers(value["wxyz"], 4, "pose wxyz")
        elif "xyzw" in value:
            x, y, z, w = _numbers(value["xyzw"], 4, "pose xyzw")
        else:
            raise DatagramError("malformed", "pose object needs 'xyz' and 'wxyz' (or 'xyzw')")
        pose[:3, :3] = _quat_matrix(w, x, y, z)
        return pose
    flat = value
    if isinstance(value, list) and len(value) == 4 and all(isinstance(r, list) for r in value):
        flat = [v for row in value for v in row]
    pose = np.array(_numbers(flat, 16, "pose matrix"), dtype=float).reshape(4, 4)
    if not np.allclose(pose[3], [0.0, 0.0, 0.0, 1.0], atol=1e-9):
        raise DatagramError("malformed", "pose matrix last row must be 0 0 0 1")
    rot = pose[:3, :3]
    if np.abs(rot.T @ rot - np.eye(3)).max() > ORTHONORMAL_TOL or np.linalg.det(rot) < 0:
        raise DatagramError("malformed", "pose rotation is not orthonormal with det +1")
    return pose


def decode(body: bytes, num_poses: int, num_grippers: int) -> PoseDatagram:
    """Parse and validate a datagram body; raises :class:`DatagramError` (never anything else)."""
    try:
        msg = json.loads(body.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as err:
        raise DatagramError("malformed", f"not UTF-8 JSON: {err}") from err
    if not isinstance(msg, dict):
        raise DatagramError("malformed", "datagram is not a JSON object")
    if msg.get("v", SCHEMA_VERSION) != SCHEMA_VERSION:
        raise DatagramError("malformed", f"schema version {msg.get('v')!r}, this receiver speaks {SCHEMA_VERSION}")
    seq, t = msg.get("seq"), msg.get("t")
    if not isinstance(seq, int) or isinstance(seq, bool):
        raise DatagramError("malformed", "'seq' must be an integer")
    if not isinstance(t, (int, float)) or isinstance(t, bool) or not math.isfinite(float(t)):
        raise DatagramError("malformed", "'t' must be a finite number of seconds")
    poses = msg.get("poses")
    if not isinstance(poses, list) or len(poses) != num_poses:
        raise DatagramError("malformed", f"'poses' must list {num_poses} pose(s), one per end effector")
    parsed = np.stack([parse_pose(p) for p in poses])
    gripper = None
    if "gripper" in msg and msg["gripper"] is not None:
        raw = msg["gripper"]
        values = [raw] if isinstance(raw, (int, float)) and not isinstance(raw, bool) else raw
        gripper = np.clip(np.array(_numbers(values, num_grippers, "'gripper'")), 0.0, 1.0)
    return PoseDatagram(seq=seq, t=float(t), poses=parsed, gripper=gripper)
