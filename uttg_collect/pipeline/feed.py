"""Hand one converted input to the follower and record what became of it (shared by both clocks)."""

from __future__ import annotations

import logging

import numpy as np

from uttg_collect.pipeline.episode_log import EpisodeLog
from uttg_collect.pipeline.watchdog import InputWatchdog
from uttg_collect.trajectory.follower import Follower, InvalidTargetError

logger = logging.getLogger(__name__)


def push_target(
    follower: Follower, log: EpisodeLog, watchdog: InputWatchdog, now: float, row: int, stamp: float,
    target: np.ndarray,
) -> bool:
    """``follower.push(stamp, target)``; logs the outcome for input ``row``; True when accepted."""
    try:
        status = follower.push(stamp, target)
    except InvalidTargetError as err:
        logger.warning("follower refused input row %d: %s", row, err)
        log.set_status(row, "invalid")
        return False
    log.set_status(row, status.value)
    if status.accepted:
        watchdog.feed(now)
    return status.accepted
