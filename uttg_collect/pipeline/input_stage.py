"""Source samples -> logged input rows and joint targets: clock mapping, validation; the IK step of pose samples.

Bad samples (NaN, wrong shape, non-orthonormal pose) are rejected, counted and logged, and the stream goes
on. The first pose sample of an episode is solved to convergence without a step budget: getting from the
robot's posture to the first target is the trajectory generator's point-to-point move, not IK's job; every
later sample is one velocity-limited IK step of the sample's own period.
"""

from __future__ import annotations

import logging

import numpy as np

from uttg_collect.kinematics.ik import PoseIK
from uttg_collect.pipeline.clocks import ClockMapper
from uttg_collect.pipeline.episode_log import InputLog, InputRow
from uttg_collect.sources.base import Sample

logger = logging.getLogger(__name__)

SETTLE_ITERATIONS = 200


class PoseSolver:
    """One IK step per pose sample (see module docstring); the first sample of an episode settles fully."""

    def __init__(self, ik: PoseIK, period: float) -> None:
        self.ik = ik
        self.period = period
        self._last_t: float | None = None

    def reset(self, start_action: np.ndarray) -> None:
        self._last_t = None
        self.ik.reset(np.asarray(start_action, dtype=float))

    def solve(self, poses: np.ndarray, gripper: np.ndarray | None, t: float) -> tuple[np.ndarray, float, float]:
        """``(joint target, position error mm, rotation error deg)``; ``ValueError`` for an unusable sample."""
        if gripper is not None:
            if not np.all(np.isfinite(gripper)):
                raise ValueError("gripper values contain NaN or inf")
            gripper = np.clip(gripper, 0.0, 1.0)
        self.ik.check_targets(poses)
        if self._last_t is None:
            for _ in range(SETTLE_ITERATIONS):
                result = self.ik.solve(poses, dt=1.0, gripper=gripper)
                if result.pos_err_mm < 1e-2 and result.rot_err_deg < 1e-2:
                    break
        else:
            dt = float(np.clip(t - self._last_t, 0.2 * self.period, 5.0 * self.period))
            result = self.ik.solve(poses, dt=dt, gripper=gripper)
        self._last_t = t
        return np.asarray(result.action, dtype=float), result.pos_err_mm, result.rot_err_deg


class InputStage:
    """Converts :class:`Sample` objects into logged input rows with their joint targets; pose samples keep
    their poses for the planner's :class:`PoseSolver` (on the wall clock that runs in the planner process,
    where PlaCo holding the GIL cannot delay the servo). One instance per pipeline, reset per episode."""

    def __init__(self, action_dim: int, foreign_clock: bool = False) -> None:
        self.action_dim = action_dim
        self.mapper = ClockMapper() if foreign_clock else None
        self.log: InputLog | None = None
        self.rejected = 0

    def reset(self, log: InputLog) -> None:
        self.log = log
        self.rejected = 0
        if self.mapper is not None:
            self.mapper.reset()

    def prepare(self, sample: Sample) -> tuple[int, float, InputRow]:
        """Log the sample; joint samples get their target, pose samples are left for a solver.

        A rejected sample has ``row.reason`` set (and no target).
        """
        assert self.log is not None, "reset() first"
        t = self.mapper.map(sample.t, sample.t_arrival) if self.mapper is not None else float(sample.t)
        row = InputRow(
            stamp_raw=float(sample.t),
            stamp=t,
            arrival=float(sample.t_arrival),
            seq=sample.seq,
            q=None if sample.q is None else np.array(sample.q, dtype=float),
            poses=None if sample.poses is None else np.array(sample.poses, dtype=float),
            gripper=None if sample.gripper is None else np.array(sample.gripper, dtype=float),
        )
        index = self.log.add_input(row)
        try:
            if not np.isfinite(t):
                raise ValueError(f"time stamp {sample.t} is not finite")
            if sample.q is not None:
                row.target = self._joints(row)
        except ValueError as err:
            self.reject(row, err)
        return index, t, row

    def reject(self, row: InputRow, err: BaseException | str) -> None:
        row.reason = str(err)
        row.target = None
        self.rejected += 1
        if self.rejected <= 5 or self.rejected % 100 == 0:
            logger.warning("input sample %d rejected (%d so far): %s", row.seq, self.rejected, err)

    def _joints(self, row: InputRow) -> np.ndarray:
        q = row.q
        if q is None or q.shape != (self.action_dim,):
            raise ValueError(f"joint sample has shape {None if q is None else q.shape}, expected ({self.action_dim},)")
        if not np.all(np.isfinite(q)):
            raise ValueError("joint sample contains NaN or inf")
        return q.copy()
