"""A small deterministic joint source for pipeline tests: a smooth motion around home at a chosen rate,
optionally with a gap (stall) and a failure time."""

from __future__ import annotations

import numpy as np

from uttg_collect.sources.base import EpisodeContext, Sample, Source


class WaveSource(Source):
    name = "wave"
    kind = "joints"

    def __init__(
        self,
        home: np.ndarray,
        rate_hz: float = 25.0,
        duration_s: float = 1.0,
        amplitude: float = 0.1,
        gap: tuple[float, float] | None = None,
        fail_at: float | None = None,
        live: bool = False,
    ) -> None:
        super().__init__()
        self.home, self.rate, self.duration, self.amplitude = np.asarray(home, float), rate_hz, duration_s, amplitude
        self.gap, self.fail_at, self.live = gap, fail_at, live
        self._k = 0

    @property
    def nominal_rate(self) -> float:
        return self.rate

    def target(self, t: float) -> np.ndarray:
        q = self.home.copy()
        q[0] += self.amplitude * np.sin(2 * np.pi * 0.5 * t)
        return q

    def start_episode(self, episode: EpisodeContext) -> None:
        self._k = 0
        self._failure = None

    def poll(self, now: float) -> list[Sample]:
        out = []
        if self.fail_at is not None and now >= self.fail_at:
            self._failure = "test source unplugged"
            return out
        while self._k / self.rate <= min(now, self.duration) + 1e-9:
            t = self._k / self.rate
            self._k += 1
            if self.gap and self.gap[0] <= t < self.gap[1]:
                continue
            out.append(Sample(t=t, t_arrival=t, q=self.target(t), seq=self._k))
        return out

    def finished(self) -> bool:
        return self._k / self.rate > self.duration
