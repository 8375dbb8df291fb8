"""Quality figures of one recorded episode, from its LeRobot columns and its UTTG record.

Smoothness is measured twice: on the ``action`` column at the dataset fps (what a policy is trained on, always
available) and on the output-rate command stream (what the robot was sent: the stored ``command_q``, or when
only the raw input is stored, the input re-generated offline through the recorded method). Latency and
tracking error compare the command with the operator's accepted joint targets (after IK), as the recorder's
own metrics do. Arm joints only, except the input counts (see :mod:`.layout`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uttg_collect import metrics
from uttg_collect.replay.dataset import EpisodeFrames
from uttg_collect.replay.layout import ActionLayout
from uttg_collect.replay.records import EpisodeRecord
from uttg_collect.trajectory.limits import JointLimits

logger = logging.getLogger(__name__)

#: ``target_status`` codes (``uttg_collect.pipeline.episode_log.STATUS_CODES``)
ACCEPTED, CLIPPED, DROPPED, INVALID, NOT_PUSHED = (0,), (1,), (2, 3, 4), (5,), (-1,)


@dataclass
class EpisodeQuality:
    index: int
    figures: dict[str, Any] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    readable: bool = True  # False when the frames could not be read (nothing but the record is known)


def _finite(x: float | None) -> float | None:
    return float(x) if x is not None and np.isfinite(x) else None


def smoothness(y: np.ndarray, dt: float) -> tuple[float | None, float | None]:
    """MAV [rad/s²] and jerk RMS [rad/s³] of ``y`` ``(M, J)`` sampled every ``dt``."""
    return _finite(metrics.mav(y, dt)), _finite(metrics.jerk_rms(y, dt))


def accepted_targets(record: EpisodeRecord) -> tuple[np.ndarray, np.ndarray]:
    """Stamps ``(K,)`` and joint targets ``(K, A)`` the follower accepted (or clipped)."""
    a = record.arrays
    if "target_q" not in a or "target_status" not in a or "input_stamp" not in a:
        return np.zeros(0), np.zeros((0, 0))
    ok = np.isin(a["target_status"], ACCEPTED + CLIPPED) & np.all(np.isfinite(a["target_q"]), axis=1)
    return np.asarray(a["input_stamp"], float)[ok], np.asarray(a["target_q"], float)[ok]


def regenerate_commands(
    record: EpisodeRecord, limits: JointLimits, layout: ActionLayout, start_q: np.ndarray, duration_s: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """The recorded method's output for the stored input, offline (no sim): ``(t (M,), q (M, A))``.

    The follower is built as the recording rig builds it (planning limits with the gripper margin, one
    planner per actuator group); the episode record does not store the groups, so the robot's are used.
    """
    from uttg_collect.evaluation.stream import InputStream, run_follower
    from uttg_collect.methods import make_follower
    from uttg_collect.pipeline.rig import planning_limits

    rate_in, rate_out = record.rate("input_hz"), record.rate("output_hz")
    if not (record.method and rate_in and rate_out) or "target_q" not in record.arrays:
        return None
    a = record.arrays
    valid = np.all(np.isfinite(a["target_q"]), axis=1) & (a["target_status"] != INVALID[0])
    if valid.sum() < 2:
        return None
    stream = InputStream(
        np.asarray(a["input_stamp"], float)[valid],
        np.asarray(a["input_arrival"], float)[valid],
        np.asarray(a["target_q"], float)[valid],
    )
    plan_limits = planning_limits(limits, layout.grippers, float(record.meta.get("gripper_margin", 1.0)))
    groups = record.meta.get("groups") or layout.groups  # the rig plans each arm and gripper on its own
    follower = make_follower(record.method, plan_limits, rate_in, rate_out, groups)
    # the recorder's ticks: k / rate_out for k < duration * rate_out (the last one a tick before the end)
    run = run_follower(follower, stream, rate_out, np.asarray(start_q, float), duration_s - 1.0 / rate_out)
    return run.times, run.positions


def _latency(figures: dict, t: np.ndarray, y: np.ndarray, ref_t: np.ndarray, ref_q: np.ndarray) -> None:
    from uttg_collect.pipeline.episode_metrics import EDGE_S, MAX_LAG_S

    if len(ref_t) == 0 or len(t) < 4:
        return
    # Short episodes: search a shorter lag range so half the window is still left to compare.
    max_lag = min(MAX_LAG_S, max((t[-1] - t[0] - 2 * EDGE_S) / 2, 0.05))
    window = (ref_t >= t[0] + EDGE_S) & (ref_t + max_lag <= t[-1] - EDGE_S)
    if window.sum() < 5:
        return
    lat = metrics.latency(t, y, ref_t[window], ref_q[window], max_lag=max_lag)
    figures.update(
        latency_ms=1e3 * lat.latency,
        latency_at_cap=bool(lat.latency >= max_lag - 1e-3),
        tracking_error_mrad=1e3 * lat.error,
        tracking_error_lag0_mrad=1e3 * lat.error_lag0,
        max_error_mrad=1e3 * lat.max_error,
    )


def _inputs(figures: dict, record: EpisodeRecord) -> None:
    a = record.arrays
    if "target_status" in a:
        status = np.asarray(a["target_status"])

        def count(codes: tuple[int, ...]) -> int:
            return int(np.isin(status, codes).sum())

        figures.update(
            input_samples=int(len(status)),
            input_accepted=count(ACCEPTED + CLIPPED),
            input_clipped=count(CLIPPED),
            input_dropped=count(DROPPED),
            input_invalid=count(INVALID),
            input_not_pushed=count(NOT_PUSHED),
        )
    elif record.meta.get("inputs"):
        inputs = record.meta["inputs"]
        figures.update(
            input_samples=inputs.get("samples"),
            input_accepted=inputs.get("accepted"),
            input_dropped=inputs.get("dropped"),
            input_invalid=inputs.get("invalid"),
        )
    stamps = np.asarray(a.get("input_stamp", []), float)
    gaps = np.diff(stamps)[np.diff(stamps) > 0] if len(stamps) > 2 else np.zeros(0)
    if gaps.size:
        figures.update(input_rate_hz=float(1.0 / np.median(gaps)), input_max_gap_ms=float(1e3 * gaps.max()))
    for key, name in (("ik_pos_err_mm", "ik_pos_err_mm"), ("ik_rot_err_deg", "ik_rot_err_deg")):
        values = np.asarray(a.get(key, []), float)
        values = values[np.isfinite(values)]
        if values.size:
            figures[f"{name}_p95"] = float(np.percentile(values, 95))
            figures[f"{name}_max"] = float(values.max())


def episode_quality(
    frames: EpisodeFrames, record: EpisodeRecord | None, layout: ActionLayout, limits: JointLimits | None, fps: float
) -> EpisodeQuality:
    """Every figure of episode ``frames.index`` that its data supports (see module docstring)."""
    q = EpisodeQuality(frames.index)
    f = q.figures
    arm = list(layout.arm)
    f["frames"] = int(len(frames.action))
    f["duration_s"] = len(frames.action) / fps
    f["action_mav"], f["action_jerk_rms"] = smoothness(frames.action[:, arm], 1.0 / fps)
    err = np.abs(frames.state[:, arm] - frames.action[:, arm])
    f["state_error_mrad"], f["state_error_max_mrad"] = 1e3 * float(err.mean()), 1e3 * float(err.max())
    arm_limits = limits.subset(arm) if limits is not None else None
    if arm_limits is not None:
        f["limit_violations_action"] = metrics.limit_violations(frames.action[:, arm], 1.0 / fps, arm_limits)
    if record is None:
        return q
    q.problems.extend(record.problems)
    outcome = record.meta.get("outcome") or {}
    f.update(
        success=outcome.get("success"),
        max_reward=outcome.get("max_reward"),
        end_reason=outcome.get("reason"),
        method=record.method,
        mode=record.meta.get("mode"),
        input_hz=record.rate("input_hz"),
        output_hz=record.rate("output_hz"),
        clipped_commands=(record.meta.get("sim") or {}).get("clipped_commands"),
        **(record.meta.get("servo") or {}),
    )
    commands = None
    if record.has_commands:
        commands = (np.asarray(record.arrays["command_t"], float), np.asarray(record.arrays["command_q"], float))
        f["command_source"] = "recorded"
    elif record.has_input and limits is not None:
        commands = regenerate_commands(record, limits, layout, frames.state[0], len(frames.action) / fps)
        f["command_source"] = "regenerated" if commands is not None else None
    if commands is not None and len(commands[0]) >= 4:
        t, y = commands[0], commands[1][:, arm]
        dt = float(np.median(np.diff(t)))
        f["command_mav"], f["command_jerk_rms"] = smoothness(y, dt)
        if arm_limits is not None:
            f["limit_violations_command"] = metrics.limit_violations(y, dt, arm_limits)
        ref_t, ref_q = accepted_targets(record)
        if len(ref_t):
            _latency(f, t, y, ref_t, ref_q[:, arm])
    elif record.meta.get("metrics"):  # no arrays: the recorder's own figures
        stored = record.meta["metrics"]
        f.update(
            command_source="record metadata",
            command_mav=stored.get("mav"),
            command_jerk_rms=stored.get("jerk_rms"),
            latency_ms=stored.get("latency_ms"),
            tracking_error_mrad=stored.get("tracking_error_mrad"),
            limit_violations_command=stored.get("limit_violations"),
        )
    _inputs(f, record)
    return q
