"""``lerobot-linear``: LeRobot 0.6.1's ``ActionInterpolator`` (``lerobot-rollout --interpolation_multiplier``)
behind the :class:`Follower` interface, called through LeRobot itself so the benchmark measures what LeRobot
ships. Kept outside ``uttg_collect.trajectory`` so that package never imports LeRobot (and torch).

How LeRobot's control loop maps onto ``state(t)`` (``lerobot/rollout/strategies/core.py: send_next_action``):
the loop ticks at ``multiplier x fps``; on each tick, if the interpolator's buffer is used up it takes a new
action when one is available, then sends ``get()`` (nothing when that is None, so the robot keeps the last
command). Here:

- output ticks are the grid ``t0 + k / rate_out`` from ``reset(t0, q)``; ``multiplier = round(rate_out /
  rate_in)`` (at least 1), so one input step is spread over ``multiplier`` ticks;
- a pushed sample stands for the action the loop would read; when the buffer is used up, the tick takes the
  newest sample pushed since the previous ``state`` call or earlier (older unused ones are skipped, as a
  teleop loop reads the current leader position; ``skipped`` counts them);
- ticks that passed between two ``state`` calls are replayed in order, but samples pushed in between become
  available only at the last tick at or before ``t`` (like ``linear``: an input takes effect at the first
  output time after it arrived);
- ``state(t)`` is the command sent at the latest tick at or before ``t`` (held when ``get()`` is None, and
  the reset position before the first action). LeRobot's first action after ``reset`` is sent as it is,
  without a ramp from the robot's position. The velocity is the ramp's slope while the buffer is being sent
  (``(a - prev) / (multiplier / rate_out)``) and zero when holding; the acceleration is zero.

So with samples exactly every ``multiplier`` ticks, the k-th tick after a sample's arrival sends
``prev + k / multiplier * (a - prev)`` for k = 1..multiplier: the same ramp as ``linear`` but one output tick
earlier (``linear`` sends ``prev`` at the arrival tick, LeRobot already ``prev + (a - prev) / multiplier``).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from lerobot.utils.action_interpolator import ActionInterpolator

from uttg_collect.trajectory.follower import Follower, State
from uttg_collect.trajectory.limits import JointLimits

# a state() time this close below a tick (in ticks) counts as that tick: float grids like t0 + k/rate_out
_TICK_EPS = 1e-6


def lerobot_multiplier(rate_in: float, rate_out: float) -> int:
    """``--interpolation_multiplier`` for these rates: the nearest integer ratio, at least 1."""
    return max(1, round(rate_out / rate_in))


class LeRobotLinear(Follower):
    """LeRobot's ``ActionInterpolator`` ticked at ``rate_out``, fed the newest pushed sample when it asks."""

    def __init__(self, limits: JointLimits, rate_in: float, rate_out: float) -> None:
        super().__init__(limits)
        self.rate_out = float(rate_out)
        self.multiplier = lerobot_multiplier(rate_in, rate_out)
        self.interpolator = ActionInterpolator(multiplier=self.multiplier)
        self.skipped = 0  # samples never handed to the interpolator (a newer one was there when it asked)

    def _reset(self, t: float, q: np.ndarray) -> None:
        self.interpolator.reset()
        self._t0 = t
        self._tick = -1  # last tick processed
        self._command = q.copy()
        self._velocity = np.zeros_like(q)
        self._ready: np.ndarray | None = None  # newest sample a tick may take
        self._incoming: np.ndarray | None = None  # pushed since the last state() call
        self._prev_action: np.ndarray | None = None

    def _push(self, t: float, q: np.ndarray) -> None:
        if self._incoming is not None:
            self.skipped += 1
        self._incoming = q

    def _state(self, t: float) -> State:
        last = math.floor((t - self._t0) * self.rate_out + _TICK_EPS)
        while self._tick < last:
            self._tick += 1
            if self._tick == last and self._incoming is not None:
                if self._ready is not None:
                    self.skipped += 1
                self._ready, self._incoming = self._incoming, None
            self._step()
        return self._command.copy(), self._velocity.copy(), np.zeros_like(self._velocity)

    def _step(self) -> None:
        """One tick of LeRobot's loop: refill the interpolator if it asks and can be fed, then send."""
        interpolator = self.interpolator
        if interpolator.needs_new_action() and self._ready is not None:
            action = self._ready
            self._ready = None
            interpolator.add(torch.from_numpy(action))
            ramp = self.multiplier > 1 and self._prev_action is not None
            slope = (action - self._prev_action) * self.rate_out / self.multiplier if ramp else None
            self._velocity = slope if slope is not None else np.zeros_like(action)
            self._prev_action = action
        sent = interpolator.get()
        if sent is None:
            self._velocity = np.zeros_like(self._command)
            return
        self._command = sent.numpy().astype(float)
