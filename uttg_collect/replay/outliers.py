"""Which episodes to drop: unreadable ones, failed ones, and those much rougher than the rest.

Roughness outliers use a robust z-score (Iglewicz & Hoaglin's modified z, 0.6745 (x - median) / MAD) on the
logarithm of MAV and jerk RMS of the ``action`` column: smoothness figures are positive and spread
multiplicatively, so the log makes "3x rougher" count the same in any dataset. Only the rough side is flagged
(a smoother demo is no defect), and the MAD is floored (``MAD_FLOOR`` in log units, ~10 %) so a very uniform
dataset - e.g. a scripted operator - does not flag an episode that is merely 20 % rougher.

Each episode is scored against the *other* episodes (leave-one-out), so a rough episode cannot widen its own
yardstick. With few episodes it would: of three, the MAD is the smaller of the other two's deviations, so an
episode twice as rough as two that differ by 30 % would hide behind their spread (z 1.8 instead of 4.2).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from uttg_collect.replay.episode_quality import EpisodeQuality

#: modified z above which an episode is an outlier (Iglewicz & Hoaglin's recommendation)
Z_THRESHOLD = 3.5
MAD_FLOOR = 0.1
#: at least this many episodes with a figure before robust z-scores mean anything
MIN_EPISODES = 3
ROUGHNESS_KEYS = {"action_mav": "MAV", "action_jerk_rms": "jerk RMS"}


@dataclass
class FlagRules:
    z_threshold: float = Z_THRESHOLD
    flag_failed: bool = True


@dataclass
class RobustScale:
    """Median and (floored) MAD of the log of one figure over all episodes; ``z`` of each episode against the
    others, whose median is ``others_median``; ``limit``, the value the roughest episode had to exceed (its
    threshold against the others: the line a histogram draws)."""

    key: str
    median: float
    mad: float
    limit: float
    z: dict[int, float] = field(default_factory=dict)
    others_median: dict[int, float] = field(default_factory=dict)


def robust_scale(values: dict[int, float | None], key: str, z_threshold: float) -> RobustScale | None:
    """Modified z-scores of ``log(values)``; None with fewer than :data:`MIN_EPISODES` positive values."""
    good = {i: float(v) for i, v in values.items() if v is not None and np.isfinite(v) and v > 0}
    if len(good) < MIN_EPISODES:
        return None
    index = list(good)
    logs = np.log(np.array(list(good.values())))

    def centre_and_spread(values: np.ndarray) -> tuple[float, float]:
        median = float(np.median(values))
        return median, max(float(np.median(np.abs(values - median))), MAD_FLOOR)

    median, mad = centre_and_spread(logs)
    roughest = int(np.argmax(logs))
    z, others_median, limit = {}, {}, np.inf
    for k, i in enumerate(index):
        centre, spread = centre_and_spread(np.delete(logs, k))
        z[i] = 0.6745 * (logs[k] - centre) / spread
        others_median[i] = float(np.exp(centre))
        if k == roughest:
            limit = float(np.exp(centre + z_threshold * spread / 0.6745))
    return RobustScale(key, float(np.exp(median)), mad, limit, z, others_median)


#: figures that must be 0 in an episode whose commands a robot could have been sent as they are
SAFETY_KEYS = {
    "limit_violations_command": "commands beyond the limits",
    "command_underruns": "servo underruns (the planner fell behind)",
    "guard_acted": "output guard acted",
}


def safety_reasons(figures: dict) -> list[str]:
    """A flag for every non-zero safety figure (see ``SAFETY_KEYS``)."""
    return [f"{label}: {figures[key]}" for key, label in SAFETY_KEYS.items() if figures.get(key)]


def flag_episodes(
    episodes: Iterable[EpisodeQuality], rules: FlagRules
) -> tuple[dict[int, list[str]], dict[str, RobustScale]]:
    """Reasons per flagged episode, and the scales used (for the report and the histogram thresholds)."""
    episodes = list(episodes)
    flags: dict[int, list[str]] = {}
    scales: dict[str, RobustScale] = {}
    for key in ROUGHNESS_KEYS:
        scale = robust_scale({q.index: q.figures.get(key) for q in episodes if q.readable}, key, rules.z_threshold)
        if scale is not None:
            scales[key] = scale
    for q in episodes:
        reasons = []
        if not q.readable:
            reasons.append("unreadable: " + "; ".join(q.problems))
        elif q.problems:
            reasons.append("damaged: " + "; ".join(q.problems))
        reasons += safety_reasons(q.figures)
        if rules.flag_failed and q.figures.get("success") is False:
            reasons.append(f"task failed (max reward {q.figures.get('max_reward')})")
        for key, label in ROUGHNESS_KEYS.items():
            scale = scales.get(key)
            z = scale.z.get(q.index) if scale else None
            if scale is not None and z is not None and z > rules.z_threshold:
                reference = scale.others_median[q.index]
                reasons.append(
                    f"{label} outlier: {q.figures[key]:.3g} vs the others' median {reference:.3g} (robust z {z:.1f})"
                )
        if reasons:
            flags[q.index] = reasons
    return flags, scales
