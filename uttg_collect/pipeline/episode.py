"""An episode's inputs (``EpisodeSpec``) and what came out of it (``EpisodeResult``), on either clock."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uttg_collect.pipeline.episode_log import EpisodeLog


@dataclass
class EpisodeSpec:
    index: int
    seed: int
    time_limit_s: float
    #: initial object poses to reset to (e.g. from a replayed recording); None = drawn from the seed
    scene_poses: dict[str, np.ndarray] | None = None


@dataclass
class EpisodeResult:
    index: int
    seed: int
    clock: str
    reason: str
    discard: bool
    stop_session: bool
    frames: int
    sim_s: float
    wall_s: float
    success: bool
    max_reward: float
    scene: dict[str, Any]
    log: EpisodeLog
    follower_stats: dict[str, Any] = field(default_factory=dict)
    source_stats: dict[str, int] = field(default_factory=dict)
    counters: dict[str, Any] = field(default_factory=dict)

    @property
    def realtime_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("inf")


#: called after each frame with (frame index, sim time, success so far)
ProgressFn = Callable[[int, float, bool], None]


def follower_summary(follower: Any) -> dict[str, Any]:
    """JSON-able follower counters (accepted, clipped, dropped..., plans, plan time)."""
    stats = follower.stats
    plans = np.asarray(stats.plan_seconds, dtype=float)
    out: dict[str, Any] = {
        key: int(getattr(stats, key))
        for key in ("accepted", "clipped", "dropped_duplicate", "dropped_out_of_order", "dropped_future", "plans")
    }
    out["rejected_plans"] = int(getattr(follower, "rejected_plans", 0))
    out["plan_ms_p99"] = float(1e3 * np.percentile(plans, 99)) if plans.size else None
    return out
