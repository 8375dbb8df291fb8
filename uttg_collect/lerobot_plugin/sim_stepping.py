"""One LeRobot control step of a sim robot: ``1/fps`` simulated seconds, the command interpolated inside it.

Why interpolate: LeRobot sends one action per loop tick (30-60 Hz) while a servo is fed at 200-1000 Hz.
Holding each action for the whole tick would make the simulated arm jerk at the loop rate; moving the command
linearly from the previous action to the new one over ``substeps`` sub-ticks is what a servo fed at the
output rate sees. Lerobot-record and lerobot-replay then drive the scene identically from the same actions.
"""

from __future__ import annotations

import time
from collections import deque
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # MuJoCo is imported by connect(), not by this module
    from uttg_collect.envs.sim_env import EpisodeStatus, MujocoTaskEnv


def step_interpolated(env: MujocoTaskEnv, goal: np.ndarray, t_end: float, substeps: int) -> EpisodeStatus | None:
    """Move ``env``'s command from its current one to ``goal`` in ``substeps`` equal sub-ticks ending at ``t_end``.

    ``env`` is a ``MujocoTaskEnv``; ``goal`` is validated (finite, right length) and clipped by it. Returns
    the env's status after the last sub-tick (None for no sub-tick).
    """
    start = np.asarray(env.command, dtype=float)
    goal = env.validate_action(goal)
    t0 = float(env.time)
    status: EpisodeStatus | None = None
    for j in range(1, substeps + 1):
        fraction = j / substeps
        env.set_command(start + (goal - start) * fraction)
        status = env.advance_to(t0 + (t_end - t0) * fraction)
    return status


def substeps_for(fps: float, rate_out: float) -> int:
    """Sub-ticks per step so that the command is updated at ``rate_out`` (at least one)."""
    return max(1, int(round(rate_out / fps)))


class LoopRateMonitor:
    """Warns once when the caller's loop runs clearly faster than ``fps`` (``--robot.fps`` left unmatched).

    A slower loop is normal (a busy machine) and harmless: the simulation is lock-stepped. A faster one means
    the loop's fps differs from the robot's, so simulated time runs faster than the dataset's timestamps say.
    """

    def __init__(self, fps: float, window: int = 60) -> None:
        self.fps = float(fps)
        self._window = window
        self._stamps: deque[float] = deque(maxlen=window)
        self.warned = False

    def tick(self, now: float | None = None) -> str | None:
        """Record one ``send_action``; returns the warning text the first time the mismatch is seen."""
        self._stamps.append(time.perf_counter() if now is None else now)
        if self.warned or len(self._stamps) < self._window:
            return None
        rate = (len(self._stamps) - 1) / max(self._stamps[-1] - self._stamps[0], 1e-9)
        if rate > 1.25 * self.fps:
            self.warned = True
            return (
                f"send_action is called at ~{rate:.0f} Hz but --robot.fps={self.fps:g}: each call advances the "
                f"simulation by 1/{self.fps:g} s, so simulated time runs {rate / self.fps:.1f}x faster than the "
                "loop. Set --robot.fps to the loop's --dataset.fps (record) or --fps (teleoperate)."
            )
        return None
