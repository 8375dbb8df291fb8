"""How a stream of messages crosses a network: bursty loss, heavy-tailed delay, in-order or datagram delivery.

Pure numpy, seeded by the caller's ``Generator``. The models are the standard ones, so their parameters can
be read off published measurements:

- loss: the Gilbert–Elliott two-state Markov chain (Gilbert 1960, Elliott 1963) in its Gilbert form —
  every message sent in the Bad state is lost, none in the Good state. Given the stationary loss rate ``π``
  and the mean burst length ``L`` (messages), ``P(Bad → Good) = 1/L`` and ``P(Good → Bad) = π / (L (1 - π))``.
- delay: a constant plus a random part — none, uniform, or a shifted log-normal given by its median and
  99th percentile (the usual fit of Wi-Fi one-way delay: a few ms typical, a tail an order of magnitude out).
- delivery: ``tcp`` (a WebSocket): nothing is lost end to end, a lost message is retransmitted after
  ``retransmit_s`` and holds back every later one (head-of-line blocking); messages released together reach
  a newest-wins reader as one (LeRobot's phone teleoperator keeps only the newest pose). ``udp``: lost
  messages are gone, and a message overtaken by a later one is discarded, as a receiver checking sequence
  numbers does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uttg_collect.trajectory.types import BoolArray

#: z-score of the 99th percentile of a standard normal distribution
Z99 = 2.3263478740408408


def gilbert_elliott(n: int, loss: float, burst: float, rng: np.random.Generator) -> np.ndarray:
    """``(n,)`` bool, True = lost; stationary loss rate ``loss`` in bursts of mean length ``burst`` messages."""
    if not 0.0 <= loss < 1.0:
        raise ValueError(f"loss rate must be in [0, 1), got {loss!r}")
    if not burst >= 1.0:
        raise ValueError(f"mean loss burst must be >= 1 message, got {burst!r}")
    if loss == 0.0 or n == 0:
        return np.zeros(n, dtype=bool)
    r = 1.0 / burst
    p = loss * r / (1.0 - loss)
    if p > 1.0:
        raise ValueError(
            f"loss {loss:g} with mean burst {burst:g} needs P(good->bad) = {p:.3g} > 1; "
            "give longer bursts or a lower rate"
        )
    lost = np.zeros(n, dtype=bool)
    state_bad = rng.random() < loss  # start in the stationary distribution
    k = 0
    while k < n:
        # sojourn times of a two-state chain are geometric: 1/r messages in Bad, 1/p in Good on average
        run = int(rng.geometric(r if state_bad else p))
        if state_bad:
            lost[k : k + run] = True
        k += run
        state_bad = not state_bad
    return lost


@dataclass(frozen=True)
class Jitter:
    """The random part of the delay: ``none``, ``uniform`` on [0, width], or ``lognormal`` (median, p99)."""

    kind: str = "none"
    width_s: float = 0.0  # uniform
    median_s: float = 0.0  # lognormal
    p99_s: float = 0.0  # lognormal

    def __post_init__(self) -> None:
        if self.kind not in ("none", "uniform", "lognormal"):
            raise ValueError(f"jitter model {self.kind!r}: choose none, uniform or lognormal")
        if self.kind == "uniform" and not (math.isfinite(self.width_s) and self.width_s >= 0):
            raise ValueError(f"uniform jitter width must be >= 0 ms, got {1000 * self.width_s!r}")
        if self.kind == "lognormal" and not (0 < self.median_s < self.p99_s < math.inf):
            raise ValueError(
                "lognormal jitter needs 0 < median < p99 (ms), got "
                f"median={1000 * self.median_s:g}, p99={1000 * self.p99_s:g}"
            )

    @property
    def sigma(self) -> float:
        """Log-normal shape: ``p99 = median * exp(Z99 * sigma)``."""
        return math.log(self.p99_s / self.median_s) / Z99

    def draw(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n,)`` extra delays [s], all >= 0."""
        if self.kind == "uniform":
            return rng.uniform(0.0, self.width_s, n)
        if self.kind == "lognormal":
            return self.median_s * np.exp(self.sigma * rng.standard_normal(n))
        return np.zeros(n)

    def describe(self) -> str:
        if self.kind == "uniform":
            return f"uniform:ms={1000 * self.width_s:g}"
        if self.kind == "lognormal":
            return f"lognormal:median={1000 * self.median_s:g}:p99={1000 * self.p99_s:g}"
        return "none"


def parse_jitter(text: str) -> Jitter:
    """``none`` | ``uniform:ms=W`` | ``lognormal:median=M:p99=P`` (milliseconds)."""
    kind, *parts = text.strip().split(":")
    params: dict[str, float] = {}
    for part in parts:
        key, sep, value = part.partition("=")
        try:
            params[key] = float(value) / 1000.0 if sep else float("nan")
        except ValueError:
            raise ValueError(f"jitter {text!r}: {part!r} is not key=number") from None
    wanted = {"none": set(), "uniform": {"ms"}, "lognormal": {"median", "p99"}}.get(kind)
    if wanted is None or set(params) != wanted:
        raise ValueError(f"jitter {text!r}: give none, uniform:ms=W or lognormal:median=M:p99=P (ms)")
    if kind == "uniform":
        return Jitter("uniform", width_s=params["ms"])
    if kind == "lognormal":
        return Jitter("lognormal", median_s=params["median"], p99_s=params["p99"])
    return Jitter()


@dataclass(frozen=True)
class Delivery:
    """Per sent message: when the reader gets it and whether it gets it at all."""

    arrivals: np.ndarray  # (n,) [s]; meaningless where not kept
    kept: np.ndarray  # (n,) bool


def deliver(
    send_times: np.ndarray,
    delays: np.ndarray,
    lost: np.ndarray,
    transport: str = "tcp",
    retransmit_s: float = 0.2,
) -> Delivery:
    """Arrival of messages sent at ``send_times`` (increasing) with one-way ``delays`` and link losses ``lost``."""
    send = np.asarray(send_times, dtype=float)
    arrive = send + np.asarray(delays, dtype=float)
    if transport == "tcp":
        arrive = np.where(lost, arrive + retransmit_s, arrive)
        arrive = np.maximum.accumulate(arrive)  # in order: a late message holds back the ones behind it
        kept: BoolArray = np.ones(len(send), dtype=bool)
        kept[:-1] = arrive[1:] > arrive[:-1]  # released together: a newest-wins reader sees only the last
        return Delivery(arrive, kept)
    if transport == "udp":
        kept = ~np.asarray(lost, dtype=bool)
        # a message that reaches the reader after a later-sent one has a stale sequence number: discarded
        later = np.where(kept, arrive, np.inf)[::-1]
        first_later = np.concatenate([np.minimum.accumulate(later)[::-1][1:], [np.inf]])
        kept &= arrive < first_later
        return Delivery(arrive, kept)
    raise ValueError(f"transport {transport!r}: choose tcp or udp")
