"""Per-episode figures stored with the dataset: smoothness and latency of the command stream, IK residuals,
input statistics and (wall clock) servo timing. Arm joints only for smoothness/latency/limits: grippers
move in normalized units and their planner range is padded (see ``rig.planning_limits``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from uttg_collect import metrics
from uttg_collect.pipeline.episode_log import EpisodeLog
from uttg_collect.trajectory.limits import JointLimits

#: latency is fitted on inputs at least this far from the episode's start and end [s]
EDGE_S = 0.5
MAX_LAG_S = 1.0


def _finite(x: float) -> float | None:
    return float(x) if x is not None and np.isfinite(x) else None


def command_metrics(log: EpisodeLog, limits: JointLimits, rate_out: float, arm: Sequence[int]) -> dict:
    t, q = log.commands()
    dt = 1.0 / rate_out
    arm = list(arm)
    out: dict = {"ticks": int(len(t))}
    if len(t) < 4:
        return out
    y = q[:, arm]
    out["mav"] = _finite(metrics.mav(y, dt))
    out["jerk_rms"] = _finite(metrics.jerk_rms(y, dt))
    out["limit_violations"] = metrics.limit_violations(y, dt, limits.subset(arm))
    out["nonfinite"] = metrics.nonfinite(q)
    ref_t, ref_q = log.accepted_targets()
    if len(ref_t):
        lo, hi = t[0] + EDGE_S, t[-1] - EDGE_S
        window = (ref_t >= lo) & (ref_t + MAX_LAG_S <= hi)
        if window.sum() >= 5:
            lat = metrics.latency(t, y, ref_t[window], ref_q[window][:, arm], max_lag=MAX_LAG_S)
            out["latency_ms"] = 1e3 * lat.latency
            out["tracking_error_mrad"] = 1e3 * lat.error
            out["max_error_mrad"] = 1e3 * lat.max_error
            out["tracking_error_lag0_mrad"] = 1e3 * lat.error_lag0
    return out


def input_metrics(log: EpisodeLog) -> dict:
    stamps = np.array([r.stamp for r in log.inputs], dtype=float)
    arrivals = np.array([r.arrival for r in log.inputs], dtype=float)
    codes = np.array([log.push_status.get(i, -1) for i in range(len(log.inputs))])
    out: dict[str, float | int] = {
        "samples": int(len(stamps)),
        "accepted": int(np.isin(codes, (0, 1)).sum()),
        "clipped": int((codes == 1).sum()),
        "dropped": int(np.isin(codes, (2, 3, 4)).sum()),
        "invalid": int(sum(r.target is None for r in log.inputs)),
    }
    if len(stamps) >= 3:
        gaps = np.diff(stamps)
        gaps = gaps[gaps > 0]
        if gaps.size:
            out["measured_rate_hz"] = float(1.0 / np.median(gaps))
            out["max_gap_ms"] = float(1e3 * gaps.max())
        out["delay_ms_median"] = float(1e3 * np.median(arrivals - stamps))
    return out


def ik_metrics(log: EpisodeLog) -> dict:
    pos = np.array([r.ik_pos_err_mm for r in log.inputs], dtype=float)
    rot = np.array([r.ik_rot_err_deg for r in log.inputs], dtype=float)
    pos, rot = pos[np.isfinite(pos)], rot[np.isfinite(rot)]
    if not pos.size:
        return {}
    return {
        "pos_err_mm_p95": float(np.percentile(pos, 95)),
        "pos_err_mm_max": float(pos.max()),
        "rot_err_deg_p95": float(np.percentile(rot, 95)),
        "rot_err_deg_max": float(rot.max()),
    }


def timing_metrics(log: EpisodeLog, wall_s: float, sim_s: float) -> dict:
    out = {"wall_s": float(wall_s), "realtime_factor": float(sim_s / wall_s) if wall_s > 0 else None}
    if log.command_late:
        late = 1e3 * np.asarray(log.command_late, dtype=float)
        out.update(
            tick_late_ms_p50=float(np.percentile(late, 50)),
            tick_late_ms_p99=float(np.percentile(late, 99)),
            tick_late_ms_max=float(late.max()),
            ticks_over_1ms=int((late > 1.0).sum()),
        )
    return out
