"""The replay source: a recorded operator stream played back as live input, so existing human
demonstrations become operator input for any method, rate, delay and jitter.

Episode ``i`` of the recording session plays recorded episode ``i mod n`` (of the selected ones), re-sampled
as a device polled at ``rate_hz`` would deliver it (the newest recorded sample at each poll), each sample
arriving ``delay_ms`` (+- ``jitter_ms``) after its stamp; the recorded episode's initial scene, when known,
is the scene the episode starts from.
"""

from __future__ import annotations

import numpy as np

from uttg_collect.evaluation.stream import resample
from uttg_collect.sources.base import EpisodeContext, Sample, Source, SourceConfigError, SourceContext
from uttg_collect.sources.recordings import RecordedEpisode


class ReplaySource(Source):
    name = "replay"
    kind = "joints"

    def __init__(
        self,
        episodes: list[RecordedEpisode],
        rate_hz: float | None = None,
        delay_ms: float = 0.0,
        jitter_ms: float = 0.0,
        use_recorded_scene: bool = True,
    ) -> None:
        super().__init__()
        if not episodes:
            raise SourceConfigError("replay: the recording has no episodes (or none were selected)")
        if rate_hz is not None and not rate_hz > 0:
            raise SourceConfigError(f"replay rate_hz must be > 0, got {rate_hz}")
        if delay_ms < 0 or jitter_ms < 0:
            raise SourceConfigError(f"replay delay_ms and jitter_ms must be >= 0, got {delay_ms}, {jitter_ms}")
        self.episodes = episodes
        self.rate_hz = float(rate_hz) if rate_hz else episodes[0].native_rate
        self.delay_s = delay_ms * 1e-3
        self.jitter_s = jitter_ms * 1e-3
        self.use_recorded_scene = use_recorded_scene
        self._stamps: np.ndarray = np.zeros(0)
        self._arrivals: np.ndarray = np.zeros(0)
        self._values: np.ndarray = np.zeros((0, 0))
        self._next = 0

    @property
    def nominal_rate(self) -> float:
        return self.rate_hz

    def open(self, context: SourceContext) -> None:
        super().open(context)
        width = {ep.values.shape[1] for ep in self.episodes}
        if width != {len(context.action_names)}:
            raise SourceConfigError(
                f"replay: the recording has {sorted(width)}-D actions, the robot expects {len(context.action_names)} "
                f"({', '.join(context.action_names)}); replay a recording of the same robot"
            )

    def recorded(self, episode_index: int) -> RecordedEpisode:
        return self.episodes[episode_index % len(self.episodes)]

    def initial_scene(self, episode_index: int) -> dict[str, np.ndarray] | None:
        return self.recorded(episode_index).scene if self.use_recorded_scene else None

    def start_episode(self, episode: EpisodeContext) -> None:
        rec = self.recorded(episode.index)
        stream = resample(rec.times, rec.values, self.rate_hz, self.delay_s, self.jitter_s, seed=episode.seed)
        order = np.argsort(stream.arrivals, kind="stable")
        self._stamps, self._arrivals, self._values = stream.stamps[order], stream.arrivals[order], stream.values[order]
        self._next = 0
        self._label = rec.label
        self.stats = {"samples": 0}

    def poll(self, now: float) -> list[Sample]:
        out = []
        while self._next < len(self._stamps) and self._arrivals[self._next] <= now + 1e-9:
            i = self._next
            out.append(
                Sample(t=float(self._stamps[i]), t_arrival=float(self._arrivals[i]), q=self._values[i].copy(), seq=i)
            )
            self._next += 1
        self.count("samples", len(out))
        return out

    def finished(self) -> bool:
        return self._next >= len(self._stamps)

    def describe(self) -> dict:
        info = super().describe()
        info.update(
            recorded_episode=getattr(self, "_label", None), delay_ms=self.delay_s * 1e3, jitter_ms=self.jitter_s * 1e3
        )
        return info
