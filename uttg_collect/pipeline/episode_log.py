"""Everything that happened in one episode, kept so it can be stored, replayed and re-scored later.

Rows are appended by the thread that owns them (inputs by the input stage, commands and push results by the
loop/servo thread, frames by the loop); ``arrays()`` packs them into the ``.npz`` layout documented in
:mod:`uttg_collect.dataset.episode_store`.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from uttg_collect.trajectory.follower import PushStatus

#: push outcome codes stored per input row (``target_status``)
STATUS_CODES: dict[str, int] = {
    "not_pushed": -1,  # converted, but the episode ended (or the watchdog stopped feeding) first
    PushStatus.ACCEPTED.value: 0,
    PushStatus.CLIPPED.value: 1,
    PushStatus.DROPPED_DUPLICATE.value: 2,
    PushStatus.DROPPED_OUT_OF_ORDER.value: 3,
    PushStatus.DROPPED_FUTURE.value: 4,
    "invalid": 5,  # rejected before the follower (bad pose, NaN, wrong length, IK failure)
}


@dataclass
class InputRow:
    stamp_raw: float  # the source's own stamp
    stamp: float  # on the pipeline clock
    arrival: float
    seq: int
    q: np.ndarray | None = None  # joint sample (A,)
    poses: np.ndarray | None = None  # pose sample (E, 4, 4)
    gripper: np.ndarray | None = None  # (G,)
    target: np.ndarray | None = None  # joint target given to the follower (A,), None when rejected
    ik_pos_err_mm: float = float("nan")
    ik_rot_err_deg: float = float("nan")
    reason: str | None = None  # why it was rejected


class InputLog(Protocol):
    """Where the command pipeline records inputs, what became of them, and the commands sent."""

    def add_input(self, row: InputRow) -> int: ...

    def row(self, index: int) -> InputRow | None: ...

    def set_status(self, index: int, status: str) -> None: ...

    def add_command(self, t: float, q: np.ndarray, late: float | None = None) -> None: ...


class InputCounts:
    """An :class:`InputLog` for sessions that run for hours (the LeRobot teleoperator): counts, no history.

    A row is kept only until its push outcome is known.
    """

    def __init__(self) -> None:
        self.rows = 0
        self.status: Counter[str] = Counter()
        self._pending: dict[int, InputRow] = {}

    def add_input(self, row: InputRow) -> int:
        self.rows += 1
        self._pending[self.rows - 1] = row
        return self.rows - 1

    def row(self, index: int) -> InputRow | None:
        return self._pending.get(index)

    def set_status(self, index: int, status: str) -> None:
        self.status[status] += 1
        self._pending.pop(index, None)

    def add_command(self, t: float, q: np.ndarray, late: float | None = None) -> None:
        """Commands are not kept."""


@dataclass
class EpisodeLog:
    kind: str  # "joints" or "poses"
    action_dim: int
    num_end_effectors: int = 0
    num_grippers: int = 0
    inputs: list[InputRow] = field(default_factory=list)
    push_status: dict[int, int] = field(default_factory=dict)  # input row -> STATUS_CODES value
    command_t: list[float] = field(default_factory=list)
    command_q: list[np.ndarray] = field(default_factory=list)
    command_late: list[float] = field(default_factory=list)  # wall clock only: send time - tick time [s]
    frame_t: list[float] = field(default_factory=list)

    def add_input(self, row: InputRow) -> int:
        self.inputs.append(row)
        return len(self.inputs) - 1

    def row(self, index: int) -> InputRow | None:
        return self.inputs[index]

    def set_status(self, index: int, status: str) -> None:
        self.push_status[index] = STATUS_CODES[status]

    def add_command(self, t: float, q: np.ndarray, late: float | None = None) -> None:
        self.command_t.append(t)
        self.command_q.append(np.array(q, dtype=np.float64))
        if late is not None:
            self.command_late.append(late)

    # ---- views ------------------------------------------------------------------------------------
    def commands(self) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(self.command_t, dtype=float)
        q = np.asarray(self.command_q, dtype=float).reshape(len(t), self.action_dim)
        return t, q

    def accepted_targets(self) -> tuple[np.ndarray, np.ndarray]:
        """Stamps and joint targets the follower accepted (the reference for latency and tracking)."""
        ok = {STATUS_CODES["accepted"], STATUS_CODES["clipped"]}
        rows = [i for i, r in enumerate(self.inputs) if r.target is not None and self.push_status.get(i) in ok]
        t = np.array([self.inputs[i].stamp for i in rows], dtype=float)
        q = np.array([self.inputs[i].target for i in rows], dtype=float).reshape(len(rows), self.action_dim)
        return t, q

    def arrays(self) -> dict[str, np.ndarray]:
        """The per-episode ``.npz`` content (see :mod:`uttg_collect.dataset.episode_store`)."""
        n, a = len(self.inputs), self.action_dim
        target = np.full((n, a), np.nan, dtype=np.float64)
        status = np.full(n, STATUS_CODES["not_pushed"], dtype=np.int8)
        for i, row in enumerate(self.inputs):
            if row.target is not None:
                target[i] = row.target
            else:
                status[i] = STATUS_CODES["invalid"]
            if i in self.push_status:
                status[i] = self.push_status[i]
        out: dict[str, np.ndarray] = {
            "input_kind": np.array(self.kind),
            "input_stamp_raw": np.array([r.stamp_raw for r in self.inputs], dtype=float),
            "input_stamp": np.array([r.stamp for r in self.inputs], dtype=float),
            "input_arrival": np.array([r.arrival for r in self.inputs], dtype=float),
            "input_seq": np.array([r.seq for r in self.inputs], dtype=np.int64),
            "target_q": target,
            "target_status": status,
            "ik_pos_err_mm": np.array([r.ik_pos_err_mm for r in self.inputs], dtype=np.float32),
            "ik_rot_err_deg": np.array([r.ik_rot_err_deg for r in self.inputs], dtype=np.float32),
        }
        if self.kind == "joints":
            q = np.full((n, a), np.nan)
            for i, row in enumerate(self.inputs):
                if row.q is not None and np.shape(row.q) == (a,):
                    q[i] = row.q
            out["input_q"] = q
        else:
            e, g = self.num_end_effectors, self.num_grippers
            poses = np.full((n, e, 4, 4), np.nan)
            grip = np.full((n, g), np.nan)
            for i, row in enumerate(self.inputs):
                if row.poses is not None and np.shape(row.poses) == (e, 4, 4):
                    poses[i] = row.poses
                if row.gripper is not None and np.shape(row.gripper) == (g,):
                    grip[i] = row.gripper
            out["input_pose"] = poses
            out["input_gripper"] = grip
        t, q = self.commands()
        out["command_t"] = t
        out["command_q"] = q  # float64: exactly what was sent, so its limits can be checked exactly
        if self.command_late:
            out["command_late_s"] = np.asarray(self.command_late, dtype=np.float32)
        out["frame_t"] = np.asarray(self.frame_t, dtype=float)
        return out
