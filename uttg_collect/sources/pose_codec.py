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

Validation is by physics, not only by type: :func:`decode` raises :class:`DatagramError` (and nothing else,
for any bytes) whose ``kind`` is the receiver's drop counter ``dropped_<kind>``:

- ``malformed``: not UTF-8 JSON, nested too deep, not an object, wrong schema version, a field of the wrong
  type or shape (booleans are not numbers), a matrix whose last row is not ``0 0 0 1``.
- ``oversize``: a body longer than ``max_bytes``.
- ``non_finite``: NaN or ±Infinity anywhere, including JSON numbers too large for a double (``1e400``, a
  400-digit integer).
- ``out_of_workspace``: a translation component beyond :data:`MAX_COORDINATE_M` (always), or a TCP target
  outside its end effector's :class:`Workspace` sphere (the robot's reach + a margin, see
  ``kinematics.workspace``): no joint configuration reaches it, so it is a sender or frame error.
- ``bad_rotation``: a quaternion whose norm is outside :data:`QUAT_NORM_BAND`, or a matrix rotation that is
  not orthonormal with det +1 (:data:`ORTHONORMAL_TOL`). A tracker's unit quaternion is within ~1e-3 of norm 1
  even in float16; four numbers 10 % off are not a rotation (wrong field, unit or scaling) and normalizing them
  would command an arbitrary orientation, so they are rejected instead (1e200 would even overflow to inf).
- ``bad_gripper``: a gripper value outside ``[-GRIPPER_SLACK, 1 + GRIPPER_SLACK]``. Values inside are clipped
  into 0..1 (a trigger calibrated slightly past its end stops is normal); anything farther off is not a
  gripper opening.
- ``implausible_seq``: ``seq`` outside the signed 64-bit range (it is logged as int64).
- ``implausible_time``: ``|t|`` above :data:`MAX_ABS_STAMP_S` (more than 300 years: no clock's seconds).

Whether ``seq``/``t`` fit the stream so far is the receiver's job (``pose_stream``), not the codec's.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import math
from dataclasses import dataclass

import numpy as np

from uttg_collect.errors import UttgError

SCHEMA_VERSION = 1
MAC_HEX_LEN = 64
ORTHONORMAL_TOL = 1e-3
#: accepted quaternion norms (then normalized); see the module docstring
QUAT_NORM_BAND = (0.9, 1.1)
#: translation components beyond this [m] are rejected even without a workspace (keeps all arithmetic finite)
MAX_COORDINATE_M = 100.0
#: ``|t|`` beyond this [s] is no clock's time stamp (Unix time in seconds is ~1.7e9)
MAX_ABS_STAMP_S = 1e10
#: ``seq`` must fit a signed 64-bit integer (the episode log stores it as int64)
SEQ_LIMIT = 2**63
#: gripper values within this distance outside 0..1 are clipped, farther ones rejected
GRIPPER_SLACK = 0.5
#: the largest UDP payload (IPv4)
MAX_BODY_BYTES = 65507
#: every ``kind`` a DatagramError from :func:`decode` can have
DECODE_KINDS = (
    "malformed",
    "oversize",
    "non_finite",
    "out_of_workspace",
    "bad_rotation",
    "bad_gripper",
    "implausible_seq",
    "implausible_time",
)


class DatagramError(UttgError, ValueError):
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


@dataclass(frozen=True)
class Workspace:
    """Where TCP targets may be: one sphere per end effector (``centers (E, 3)``, ``radii (E,)`` [m]), in the
    frame of the datagrams. ``inf`` radii leave only the :data:`MAX_COORDINATE_M` bound."""

    centers: np.ndarray
    radii: np.ndarray

    def __post_init__(self) -> None:
        centers = np.asarray(self.centers, dtype=float)
        radii = np.asarray(self.radii, dtype=float)
        if centers.ndim != 2 or centers.shape[1] != 3 or radii.shape != (centers.shape[0],):
            raise ValueError(f"workspace needs centers (E, 3) and radii (E,), got {centers.shape} and {radii.shape}")
        if not np.isfinite(centers).all() or not (radii > 0).all():
            raise ValueError(f"workspace centers must be finite and radii > 0, got {centers} and {radii}")
        object.__setattr__(self, "centers", centers)
        object.__setattr__(self, "radii", radii)

    def transformed(self, new_from_old: np.ndarray) -> Workspace:
        """The same spheres expressed in another frame (a rigid transform keeps the radii)."""
        m = np.asarray(new_from_old, dtype=float)
        return Workspace(self.centers @ m[:3, :3].T + m[:3, 3], self.radii)

    def check(self, poses: np.ndarray) -> None:
        """Raise ``out_of_workspace`` for the first TCP target outside its sphere."""
        if len(poses) != len(self.radii):
            raise DatagramError("malformed", f"{len(poses)} poses for a workspace of {len(self.radii)} end effectors")
        distance = np.linalg.norm(poses[:, :3, 3] - self.centers, axis=1)
        for k in np.flatnonzero(distance > self.radii):
            raise DatagramError(
                "out_of_workspace",
                f"pose {k} is {distance[k]:.3f} m from its arm's base, beyond the reach bound {self.radii[k]:.3f} m; "
                "check the sender's units (metres) and --source.base_from_sender_*, or set "
                "--source.workspace_radius_m",
            )


def sign(body: bytes, secret: bytes) -> bytes:
    """The authenticated datagram for ``body``."""
    return body + b"\n" + hmac.new(secret, body, hashlib.sha256).hexdigest().encode("ascii")


def encode(
    seq: int, t: float, poses: np.ndarray, gripper: np.ndarray | None = None, secret: bytes | None = None
) -> bytes:
    """A datagram for ``poses`` ``(E, 4, 4)`` (rows as nested lists) and optional ``gripper`` ``(G,)``."""
    body = {
        "v": SCHEMA_VERSION,
        "seq": int(seq),
        "t": float(t),
        "poses": [np.asarray(p, dtype=float).tolist() for p in np.asarray(poses).reshape(-1, 4, 4)],
    }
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


def _number(value: object, what: str) -> float:
    """A finite float from a JSON number; booleans, strings and overflowing integers are refused."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DatagramError("malformed", f"{what} must be numbers, got {type(value).__name__}")
    try:
        x = float(value)
    except OverflowError:  # a JSON integer beyond the double range
        assert isinstance(value, int)  # float(a float) does not overflow
        raise DatagramError(
            "non_finite", f"{what}: an integer of {value.bit_length()} bits does not fit a double"
        ) from None
    if not math.isfinite(x):
        raise DatagramError("non_finite", f"{what} contains NaN or inf")
    return x


def _numbers(value: object, n: int, what: str) -> list[float]:
    if type(value) is not list or len(value) != n:
        raise DatagramError("malformed", f"{what} must be a list of {n} numbers")
    return [_number(v, what) for v in value]


def _check_translation(xyz: list[float] | np.ndarray, what: str) -> None:
    if max(abs(float(v)) for v in xyz) > MAX_COORDINATE_M:
        raise DatagramError(
            "out_of_workspace",
            f"{what} {[float(v) for v in xyz]} is beyond {MAX_COORDINATE_M} m; "
            "poses are in metres in the robot base frame",
        )


def _quat_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    n = math.hypot(w, x, y, z)  # exact scaling: no overflow for 1e200, no underflow for 1e-200
    lo, hi = QUAT_NORM_BAND
    if not lo <= n <= hi:
        raise DatagramError("bad_rotation", f"quaternion norm {n:.3g} is outside [{lo}, {hi}]; send unit quaternions")
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def parse_pose(value: object) -> np.ndarray:
    """One ``POSE`` (see module docstring) as a validated 4x4 array (translation not yet workspace-checked)."""
    pose = np.eye(4)
    if type(value) is dict:
        xyz = _numbers(value.get("xyz"), 3, "pose xyz")
        if "wxyz" in value:
            w, x, y, z = _numbers(value["wxyz"], 4, "pose wxyz")
        elif "xyzw" in value:
            x, y, z, w = _numbers(value["xyzw"], 4, "pose xyzw")
        else:
            raise DatagramError("malformed", "pose object needs 'xyz' and 'wxyz' (or 'xyzw')")
        _check_translation(xyz, "pose xyz")
        pose[:3, 3] = xyz
        pose[:3, :3] = _quat_matrix(w, x, y, z)
        return pose
    flat = value
    if type(value) is list and len(value) == 4 and all(type(r) is list for r in value):
        flat = [v for row in value for v in row]
    pose = np.array(_numbers(flat, 16, "pose matrix"), dtype=float).reshape(4, 4)
    if not np.allclose(pose[3], [0.0, 0.0, 0.0, 1.0], atol=1e-9):
        raise DatagramError("malformed", "pose matrix last row must be 0 0 0 1")
    rot = pose[:3, :3]
    if np.abs(rot).max() > 1.0 + ORTHONORMAL_TOL:  # before any product: entries of a rotation are within [-1, 1]
        raise DatagramError("bad_rotation", "pose rotation has entries beyond 1; it is not orthonormal")
    if np.abs(rot.T @ rot - np.eye(3)).max() > ORTHONORMAL_TOL or np.linalg.det(rot) < 0:
        raise DatagramError("bad_rotation", "pose rotation is not orthonormal with det +1")
    _check_translation(pose[:3, 3], "pose translation")
    return pose


def _gripper(raw: object, num_grippers: int) -> np.ndarray:
    values = [raw] if isinstance(raw, (int, float)) and not isinstance(raw, bool) else raw
    out = np.array(_numbers(values, num_grippers, "'gripper'"), dtype=float)
    if out.size and (out.min() < -GRIPPER_SLACK or out.max() > 1.0 + GRIPPER_SLACK):
        raise DatagramError("bad_gripper", f"gripper values {out.tolist()} are far outside 0 (closed) .. 1 (open)")
    return np.clip(out, 0.0, 1.0)


def decode(
    body: bytes, num_poses: int, num_grippers: int, workspace: Workspace | None = None, max_bytes: int = MAX_BODY_BYTES
) -> PoseDatagram:
    """Parse and validate a datagram body; raises :class:`DatagramError` (never anything else, for any bytes).

    ``workspace``: spheres the TCP targets must lie in (in the datagram's frame); None checks only
    :data:`MAX_COORDINATE_M`.
    """
    if len(body) > max_bytes:
        raise DatagramError("oversize", f"datagram body of {len(body)} bytes exceeds {max_bytes}")
    try:
        msg = json.loads(body.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as err:  # JSONDecodeError, too many integer digits
        raise DatagramError("malformed", f"not UTF-8 JSON: {err}") from err
    except RecursionError as err:
        raise DatagramError("malformed", "JSON nested too deeply") from err
    if type(msg) is not dict:
        raise DatagramError("malformed", "datagram is not a JSON object")
    version = msg.get("v", SCHEMA_VERSION)
    if type(version) is not int or version != SCHEMA_VERSION:
        raise DatagramError("malformed", f"schema version {version!r}, this receiver speaks {SCHEMA_VERSION}")
    seq = msg.get("seq")
    if type(seq) is not int:
        raise DatagramError("malformed", "'seq' must be an integer")
    if not -SEQ_LIMIT < seq < SEQ_LIMIT:
        raise DatagramError("implausible_seq", f"'seq' of {seq.bit_length()} bits does not fit a signed 64-bit integer")
    t = _number(msg.get("t"), "'t' (seconds)")
    if abs(t) > MAX_ABS_STAMP_S:
        raise DatagramError(
            "implausible_time", f"'t' = {t:.3g} s is no clock's time stamp (|t| <= {MAX_ABS_STAMP_S:g})"
        )
    poses = msg.get("poses")
    if type(poses) is not list or len(poses) != num_poses:
        raise DatagramError("malformed", f"'poses' must list {num_poses} pose(s), one per end effector")
    parsed = np.stack([parse_pose(p) for p in poses]) if poses else np.zeros((0, 4, 4))
    if workspace is not None:
        workspace.check(parsed)
    gripper = None
    if msg.get("gripper") is not None:
        gripper = _gripper(msg["gripper"], num_grippers)
    return PoseDatagram(seq=seq, t=t, poses=parsed, gripper=gripper)
