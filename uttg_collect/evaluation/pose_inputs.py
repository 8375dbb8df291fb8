"""Pose-stream inputs for the stream benchmark: IK at input rate, then the same joint-space comparison.

The reference ("true operator motion" in joint space) is the IK solution of the native-rate pose stream;
each method sees the IK solution of the stream re-sampled at the input rate, exactly as a live pose source
would deliver it (IK runs at input rate, the trajectory generator up-converts in joint space).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uttg_collect.evaluation.recording import Episode, RecordingError
from uttg_collect.evaluation.stream import InputStream


@dataclass(frozen=True)
class PoseEpisode:
    index: int
    times: np.ndarray  # (N,)
    poses: np.ndarray  # (N, E, 4, 4)
    gripper: np.ndarray | None  # (N, G)


def is_pose_file(path: str | Path) -> bool:
    with np.load(path) as data:
        return "pose" in data.files


def load_pose_stream(path: str | Path, input_rate: float | None = None) -> list[PoseEpisode]:
    """Episodes of a ``timestamp`` (N,), ``pose`` (N, 4, 4) | (N, 2, 4, 4), [``gripper``], [``episode_index``] file."""
    path = Path(path)
    data = np.load(path)
    poses = np.asarray(data["pose"], dtype=float)
    if poses.ndim == 3:
        poses = poses[:, None]
    if poses.ndim != 4 or poses.shape[-2:] != (4, 4):
        raise RecordingError(f"{path}: 'pose' has shape {data['pose'].shape}, expected (N, 4, 4) or (N, E, 4, 4)")
    n = len(poses)
    if "timestamp" in data.files:
        times = np.asarray(data["timestamp"], dtype=float)
    elif input_rate:
        times = np.arange(n) / input_rate
    else:
        raise RecordingError(f"{path} has no 'timestamp' array; pass --input-rate HZ to give the stamps")
    gripper = np.asarray(data["gripper"], dtype=float).reshape(n, -1) if "gripper" in data.files else None
    ids = np.asarray(data["episode_index"]) if "episode_index" in data.files else np.zeros(n, int)
    episodes = []
    for ep in dict.fromkeys(ids.tolist()):
        m = ids == ep
        episodes.append(PoseEpisode(int(ep), times[m] - times[m][0], poses[m], None if gripper is None else gripper[m]))
    return episodes


def solve_episodes(
    robot, episodes: list[PoseEpisode], rate_in: float
) -> tuple[list[Episode], dict[int, InputStream], dict]:
    """IK of each episode at native rate (reference) and at ``rate_in`` (what the methods see)."""
    from uttg_collect.kinematics.ik import PoseIK
    from uttg_collect.kinematics.pose_stream import solve_pose_stream

    references, inputs, pos, rot, ms, invalid = [], {}, [], [], [], 0
    for ep in episodes:
        native_dt = float(np.median(np.diff(ep.times)))
        ref = solve_pose_stream(PoseIK(robot, dt=native_dt), ep.times, ep.poses, ep.gripper, robot.home_action)
        references.append(Episode(ep.index, ref.timestamp, ref.action))
        stamps = np.arange(ep.times[0], ep.times[-1] + 1e-9, 1.0 / rate_in)
        pick = np.searchsorted(ep.times, stamps + 1e-3 * native_dt, side="right") - 1
        grip = None if ep.gripper is None else ep.gripper[pick]
        sol = solve_pose_stream(
            PoseIK(robot, dt=1.0 / rate_in), ep.times[pick], ep.poses[pick], grip, robot.home_action
        )
        inputs[ep.index] = InputStream(stamps=sol.timestamp, arrivals=sol.timestamp.copy(), values=sol.action)
        pos.append(sol.pos_err_mm)
        rot.append(sol.rot_err_deg)
        ms.append(sol.solve_ms)
        invalid += sol.n_invalid
    summary = {
        "ik_pos_err_mm_p95": float(np.percentile(np.concatenate(pos), 95)),
        "ik_rot_err_deg_p95": float(np.percentile(np.concatenate(rot), 95)),
        "ik_ms_p99": float(np.percentile(np.concatenate(ms), 99)) if sum(len(m) for m in ms) else float("nan"),
        "ik_invalid_poses": invalid,
    }
    return references, inputs, summary
