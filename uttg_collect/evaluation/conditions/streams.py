"""Degrade a recording into what a device under a :class:`Condition` delivers, and keep the truth to score against.

The device samples the operator at instants ``τ_k`` on its own clock grid. What the method receives: the
value at ``τ_k`` with the condition's noise (joints: the newest native sample, as a polled leader arm reads
it; poses: interpolated between native samples, position linearly and orientation by slerp), stamped with
the sender's stamp (``τ_k`` plus the read's stamp error) or the reader's arrival time, after delay, loss and
delivery (``network``). What it is scored against: the true operator motion at every ``τ_k`` — sent, lost or
late alike — so a delay or a dropout costs latency and error, never moves the yardstick.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uttg_collect.evaluation.conditions.network import deliver, gilbert_elliott
from uttg_collect.evaluation.conditions.presets import Condition
from uttg_collect.evaluation.stream import InputStream, reference_at


@dataclass(frozen=True)
class Timing:
    """Per device sample: true instant, stamp the method sees, arrival, and whether it is delivered."""

    true_times: np.ndarray  # (K,) τ_k
    stamps: np.ndarray  # (K,)
    arrivals: np.ndarray  # (K,)
    kept: np.ndarray  # (K,) bool
    offset_error: np.ndarray | None = None  # (K,) device stamps: estimated minus true clock offset [s]


def device_times(t0: float, t_end: float, rate: float) -> np.ndarray:
    """The device's sample instants: a grid at ``rate`` from the first native sample (as ``resample``)."""
    return np.arange(t0, t_end + 1e-9, 1.0 / rate)


def timing(cond: Condition, tau: np.ndarray, rng: np.random.Generator) -> Timing:
    """Stamps and arrivals of samples taken at ``tau`` under ``cond``'s read, delay, jitter, loss and transport."""
    n = len(tau)
    sender = tau + (rng.uniform(0.0, cond.read_s, n) if cond.read_s > 0 else 0.0)
    delays = cond.delay_s + cond.jitter.draw(n, rng)
    lost = gilbert_elliott(n, cond.loss, cond.loss_burst, rng)
    got = deliver(tau, delays, lost, cond.transport, cond.retransmit_s)
    arrivals = np.maximum(got.arrivals, sender)  # nothing is read before it is stamped
    kept = got.kept if cond.reader == "newest" else np.ones(n, dtype=bool)
    if cond.stamps == "device":
        from uttg_collect.evaluation.conditions.clock import device_stamps

        dev = device_stamps(cond, sender, arrivals, rng)
        return Timing(tau, dev.stamps, arrivals, kept & dev.synced, dev.offset_error)
    stamps = sender if cond.stamps == "sender" else arrivals
    return Timing(tau, stamps, arrivals, kept)  # kept arrivals strictly increase (``deliver``)


def joint_condition_inputs(
    episodes: list, cond: Condition, rate: float, noisy: np.ndarray
) -> tuple[dict[int, InputStream], dict[int, tuple[np.ndarray, np.ndarray]]]:
    """Per episode: the delivered stream and the truth ``(τ, q(τ))``; noise on joint indices ``noisy`` only."""
    inputs, truths = {}, {}
    for ep in episodes:
        rng = np.random.default_rng([cond.seed, ep.index])
        tau = device_times(float(ep.times[0]), float(ep.times[-1]), rate)
        tol = 1e-3 * float(np.median(np.diff(ep.times)))
        values = ep.values[np.searchsorted(ep.times, tau + tol, side="right") - 1].copy()
        if cond.noise_mrad > 0:
            values[:, noisy] += rng.normal(0.0, cond.noise_mrad / 1000.0, (len(tau), len(noisy)))
        tm = timing(cond, tau, rng)
        k = tm.kept
        inputs[ep.index] = InputStream(stamps=tm.stamps[k], arrivals=tm.arrivals[k], values=values[k])
        truths[ep.index] = (tau, reference_at(ep.times, ep.values, tau))
    return inputs, truths


def interpolate_poses(times: np.ndarray, poses: np.ndarray, at: np.ndarray) -> np.ndarray:
    """``(len(at), E, 4, 4)``: positions linearly, orientations by slerp between the native samples."""
    from scipy.spatial.transform import Rotation, Slerp

    at = np.clip(at, times[0], times[-1])
    out = np.tile(np.eye(4), (len(at), poses.shape[1], 1, 1))
    for e in range(poses.shape[1]):
        for axis in range(3):
            out[:, e, axis, 3] = np.interp(at, times, poses[:, e, axis, 3])
        out[:, e, :3, :3] = Slerp(times, Rotation.from_matrix(poses[:, e, :3, :3]))(at).as_matrix()
    return out


def perturb_poses(poses: np.ndarray, cond: Condition, rng: np.random.Generator) -> np.ndarray:
    """Gaussian position/rotation noise per sample and end effector, plus tracking-loss outliers."""
    from scipy.spatial.transform import Rotation

    out = poses.copy()
    n, e = poses.shape[:2]
    shift = rng.normal(0.0, cond.noise_mm / 1000.0, (n, e, 3))
    turn = rng.normal(0.0, np.deg2rad(cond.noise_deg), (n, e, 3))
    if cond.outlier_rate > 0:
        bad = rng.random((n, e)) < cond.outlier_rate
        shift[bad] += cond.outlier_mm / 1000.0 * _unit(rng, int(bad.sum()))
        turn[bad] += np.deg2rad(cond.outlier_deg) * _unit(rng, int(bad.sum()))
    out[..., :3, 3] += shift
    rot = Rotation.from_rotvec(turn.reshape(-1, 3)).as_matrix().reshape(n, e, 3, 3)
    out[..., :3, :3] = poses[..., :3, :3] @ rot  # noise in the tracked frame
    return out


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.standard_normal((n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def pose_condition_inputs(robot, pose_episodes: list, cond: Condition, rate: float):
    """IK of the clean native poses (the truth) and of the delivered degraded poses (what the methods see).

    Returns ``(reference episodes, inputs, truths, ik summary)``, the first three keyed like the joint path.
    """
    from uttg_collect.evaluation.recording import Episode
    from uttg_collect.kinematics.ik import PoseIK
    from uttg_collect.kinematics.pose_stream import solve_pose_stream

    references, inputs, truths, pos, rot, ms, invalid, sent, got = [], {}, {}, [], [], [], 0, 0, 0
    clock_errors: list[np.ndarray] = []
    for ep in pose_episodes:
        rng = np.random.default_rng([cond.seed, ep.index])
        native_dt = float(np.median(np.diff(ep.times)))
        ref = solve_pose_stream(PoseIK(robot, dt=native_dt), ep.times, ep.poses, ep.gripper, robot.home_action)
        references.append(Episode(ep.index, ref.timestamp, ref.action))
        tau = device_times(float(ep.times[0]), float(ep.times[-1]), rate)
        poses = perturb_poses(interpolate_poses(ep.times, ep.poses, tau), cond, rng)
        grip = None if ep.gripper is None else np.column_stack([np.interp(tau, ep.times, g) for g in ep.gripper.T])
        tm = timing(cond, tau, rng)
        k = tm.kept
        if tm.offset_error is not None:
            clock_errors.append(np.abs(tm.offset_error[k]))
        sol = solve_pose_stream(
            PoseIK(robot, dt=1.0 / rate), tm.stamps[k], poses[k], None if grip is None else grip[k], robot.home_action
        )
        inputs[ep.index] = InputStream(stamps=sol.timestamp, arrivals=tm.arrivals[k][sol.valid], values=sol.action)
        truths[ep.index] = (tau, reference_at(ref.timestamp, ref.action, tau))
        pos.append(sol.pos_err_mm)
        rot.append(sol.rot_err_deg)
        ms.append(sol.solve_ms)
        invalid += sol.n_invalid
        sent, got = sent + len(tau), got + len(sol.timestamp)
    summary = {
        "ik_pos_err_mm_p95": float(np.percentile(np.concatenate(pos), 95)),
        "ik_rot_err_deg_p95": float(np.percentile(np.concatenate(rot), 95)),
        "ik_ms_p99": float(np.percentile(np.concatenate(ms), 99)) if sum(len(m) for m in ms) else float("nan"),
        "ik_invalid_poses": invalid,
        "inputs_delivered": got / max(sent, 1),
    }
    if clock_errors:
        err = np.concatenate(clock_errors)
        summary["clock_offset_err_ms_p50"] = float(1e3 * np.median(err))
        summary["clock_offset_err_ms_max"] = float(1e3 * err.max())
    return references, inputs, truths, summary
