"""Solve a recorded pose stream through IK at input rate (for ``uttg-evaluate stream`` and replay tools).

Invalid poses are rejected per sample, counted and logged, and the stream goes on (the IK state is left as
it was). The first valid sample is solved to convergence without a step budget, because getting from the
robot's current posture to the first target is the trajectory generator's point-to-point move, not IK's.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from uttg_collect.kinematics.errors import InvalidPoseError
from uttg_collect.kinematics.ik import PoseIK

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PoseStreamResult:
    """Per valid input sample (``M`` of them): stamps, actions and IK residuals; plus the rejected count."""

    timestamp: np.ndarray  # (M,)
    action: np.ndarray  # (M, A)
    pos_err_mm: np.ndarray  # (M,) worst end effector
    rot_err_deg: np.ndarray  # (M,)
    solve_ms: np.ndarray  # (M - 1,) wall time per sample, the settling first sample excluded
    valid: np.ndarray  # (N,) bool: which input samples were used
    n_invalid: int

    def summary(self) -> dict[str, float]:
        """The IK keys of the evaluation JSON."""
        if len(self.timestamp) == 0:
            return {
                "ik_pos_err_mm_p95": float("nan"),
                "ik_rot_err_deg_p95": float("nan"),
                "ik_ms_p99": float("nan"),
                "ik_invalid_poses": self.n_invalid,
            }
        return {
            "ik_pos_err_mm_p95": float(np.percentile(self.pos_err_mm, 95)),
            "ik_rot_err_deg_p95": float(np.percentile(self.rot_err_deg, 95)),
            "ik_ms_p99": float(np.percentile(self.solve_ms, 99)) if len(self.solve_ms) else float("nan"),
            "ik_invalid_poses": self.n_invalid,
        }


def solve_pose_stream(
    ik: PoseIK,
    timestamp: np.ndarray,
    pose: np.ndarray,
    gripper: np.ndarray | None = None,
    start_action: np.ndarray | None = None,
    settle_iterations: int = 200,
) -> PoseStreamResult:
    """``pose``: ``(N, 4, 4)`` or ``(N, E, 4, 4)``; ``gripper``: ``(N,)`` or ``(N, G)`` normalized, optional."""
    stamps = np.asarray(timestamp, dtype=float).reshape(-1)
    poses = np.asarray(pose, dtype=float)
    if poses.ndim == 3:
        poses = poses[:, None]
    if poses.ndim != 4 or poses.shape[0] != len(stamps):
        raise ValueError(
            f"pose must be (N, 4, 4) or (N, E, 4, 4) with N = len(timestamp) = {len(stamps)}, got {np.shape(pose)}"
        )
    grips = None if gripper is None else np.asarray(gripper, dtype=float).reshape(len(stamps), -1)
    ik.reset(start_action)
    valid = np.zeros(len(stamps), dtype=bool)
    actions, pos, rot, ms, used = [], [], [], [], []
    last_t: float | None = None
    for k in range(len(stamps)):
        g = None if grips is None else grips[k]
        try:
            ik.check_targets(poses[k])
        except InvalidPoseError as exc:
            log.warning("pose sample %d rejected: %s", k, exc)
            continue
        if last_t is None:  # settle on the first target: no step budget (the PTP move is the planner's job)
            for _ in range(settle_iterations):
                res = ik.solve(poses[k], dt=1.0, gripper=g)
                if res.pos_err_mm < 1e-3 and res.rot_err_deg < 1e-3:
                    break
        else:
            t0 = time.perf_counter()
            res = ik.solve(poses[k], dt=max(stamps[k] - last_t, 1e-6), gripper=g)
            ms.append((time.perf_counter() - t0) * 1e3)
        last_t = stamps[k]
        valid[k] = True
        used.append(stamps[k])
        actions.append(res.action)
        pos.append(res.pos_err_mm)
        rot.append(res.rot_err_deg)
    n_invalid = int((~valid).sum())
    if n_invalid:
        log.warning("%d of %d pose samples were invalid and skipped", n_invalid, len(stamps))
    width = ik.robot.action_dim
    return PoseStreamResult(
        timestamp=np.array(used),
        action=np.array(actions).reshape(-1, width),
        pos_err_mm=np.array(pos),
        rot_err_deg=np.array(rot),
        solve_ms=np.array(ms),
        valid=valid,
        n_invalid=n_invalid,
    )
