"""Offline stream benchmark: re-sample a recorded operator stream, run a method on a simulated clock, score it.

The native-rate recording is the reference ("true operator motion"). A method sees it as a device polled
at ``rate_in`` would deliver it (the latest native sample at each poll, optionally delayed and jittered) and
is sampled at ``rate_out``. Deterministic: the same inputs give the same outputs on any machine.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uttg_collect import metrics
from uttg_collect.errors import ConfigError
from uttg_collect.trajectory.follower import Follower, InvalidTargetError
from uttg_collect.trajectory.limits import JointLimits

#: metrics ignore the first and last half second (start-up move and final stop, spec §7)
EDGE_S = 0.5
MAX_LAG_S = 0.3


@dataclass(frozen=True)
class InputStream:
    stamps: np.ndarray  # (N,) source time of each sample [s]
    arrivals: np.ndarray  # (N,) time the method receives it [s]
    values: np.ndarray  # (N, J)


@dataclass(frozen=True)
class FollowerRun:
    times: np.ndarray  # (M,) output ticks
    positions: np.ndarray  # (M, J) commanded positions
    plan_seconds: np.ndarray  # wall time of each output tick that re-planned
    rejected: int  # samples the follower refused (non-finite, wrong length)


def resample(
    ref_t: np.ndarray,
    ref_q: np.ndarray,
    rate_in: float,
    delay_s: float = 0.0,
    jitter_s: float = 0.0,
    seed: int = 0,
) -> InputStream:
    """What a device polled at ``rate_in`` delivers: the newest native sample at each poll, then delayed."""
    stamps = np.arange(ref_t[0], ref_t[-1] + 1e-9, 1.0 / rate_in)
    # Recordings often store float32 stamps: a native sample "at" a poll instant may sit a few 1e-7 s late.
    tolerance = 1e-3 * float(np.median(np.diff(ref_t)))
    index = np.searchsorted(ref_t, stamps + tolerance, side="right") - 1
    return delayed(InputStream(stamps=stamps, arrivals=stamps.copy(), values=ref_q[index]), delay_s, jitter_s, seed)


def delayed(stream: InputStream, delay_s: float = 0.0, jitter_s: float = 0.0, seed: int = 0) -> InputStream:
    """The same samples arriving ``delay_s`` later, with uniform +-``jitter_s`` (never before their stamp)."""
    arrivals = stream.stamps + delay_s
    if jitter_s > 0:
        arrivals = arrivals + np.random.default_rng(seed).uniform(-jitter_s, jitter_s, len(arrivals))
        arrivals = np.maximum(arrivals, stream.stamps)
    return InputStream(stamps=stream.stamps, arrivals=arrivals, values=stream.values)


def reference_at(ref_t: np.ndarray, ref_q: np.ndarray, stamps: np.ndarray) -> np.ndarray:
    """True operator motion at ``stamps`` (linear interpolation of the native-rate recording)."""
    return np.column_stack([np.interp(stamps, ref_t, ref_q[:, j]) for j in range(ref_q.shape[1])])


def run_follower(
    follower: Follower, stream: InputStream, rate_out: float, start_q: np.ndarray, t_end: float
) -> FollowerRun:
    """Drive ``follower`` with ``stream`` and sample it at every output tick up to ``t_end``."""
    t0 = float(stream.stamps[0])
    ticks = t0 + np.arange(int(np.floor((t_end - t0) * rate_out)) + 1) / rate_out
    order = np.argsort(stream.arrivals, kind="stable")
    arrivals = stream.arrivals[order]
    follower.reset(t0, start_q)
    out = np.empty((len(ticks), follower.num_joints))
    plan_seconds = []
    rejected = 0
    next_sample = 0
    for n, t in enumerate(ticks):
        plans_before = follower.stats.plans
        begin = time.perf_counter()
        while next_sample < len(order) and arrivals[next_sample] <= t + 1e-12:
            i = order[next_sample]
            try:
                follower.push(stream.stamps[i], stream.values[i])
            except InvalidTargetError:
                rejected += 1
            next_sample += 1
        out[n] = follower.state(t)[0]
        if follower.stats.plans != plans_before:
            plan_seconds.append(time.perf_counter() - begin)
    return FollowerRun(ticks, out, np.asarray(plan_seconds), rejected)


@dataclass(frozen=True)
class EpisodeScore:
    mav: float
    jerk_rms: float
    latency_ms: float
    tracking_error: float
    tracking_error_lag0: float
    tracking_error_feasible: float  # over reference samples the robot's velocity/acceleration can follow
    tracking_error_lag0_feasible: float
    max_error: float
    limit_violations: int
    nonfinite: int


def score_run(
    run: FollowerRun,
    ref_t: np.ndarray,
    ref_q: np.ndarray,
    rate_out: float,
    limits: JointLimits,
    joints: np.ndarray,
) -> EpisodeScore:
    """Metrics over ``joints`` inside the window [start + 0.5 s, end - 0.5 s].

    Latency and tracking error compare the output with the true operator motion at the reference samples
    given (spec §7 uses the input waypoints: ``ref_t`` = the source stamps, ``ref_q`` = the true values there).
    """
    dt = 1.0 / rate_out
    lo, hi = ref_t[0] + EDGE_S, ref_t[-1] - EDGE_S
    in_window = (run.times >= lo) & (run.times <= hi)
    y = run.positions[in_window][:, joints]
    ref_mask = (ref_t >= lo) & (ref_t + MAX_LAG_S <= hi)
    out_t, r_t, r_q = run.times[in_window], ref_t[ref_mask], ref_q[ref_mask][:, joints]
    lat = metrics.latency(out_t, y, r_t, r_q, max_lag=MAX_LAG_S)
    feasible = metrics.feasible_samples(ref_t, ref_q[:, joints], limits.velocity[joints], limits.acceleration[joints])[
        ref_mask
    ]
    return EpisodeScore(
        mav=metrics.mav(y, dt),
        jerk_rms=metrics.jerk_rms(y, dt),
        latency_ms=1000.0 * lat.latency,
        tracking_error=lat.error,
        tracking_error_lag0=lat.error_lag0,
        tracking_error_feasible=metrics.masked_error(out_t, y, r_t, r_q, lat.latency, feasible),
        tracking_error_lag0_feasible=metrics.masked_error(out_t, y, r_t, r_q, 0.0, feasible),
        max_error=lat.max_error,
        limit_violations=metrics.limit_violations(run.positions, dt, limits),
        nonfinite=metrics.nonfinite(run.positions),
    )


def summarize(scores: list[EpisodeScore], plan_seconds: list[np.ndarray], episodes: list[int]) -> dict:
    """The JSON record of one method: means over episodes, sums of counts, plan-time statistics."""

    def mean(key: str) -> float:
        return float(np.mean([getattr(s, key) for s in scores]))

    def nanmean(key: str) -> float:  # an episode without a feasible sample has no value, not a zero
        values = np.array([getattr(s, key) for s in scores])
        return float(values[np.isfinite(values)].mean()) if np.isfinite(values).any() else float("nan")

    plans = np.concatenate(plan_seconds) if plan_seconds else np.zeros(0)
    return {
        "mav": mean("mav"),
        "jerk_rms": mean("jerk_rms"),
        "latency_ms": mean("latency_ms"),
        "tracking_error": mean("tracking_error"),
        "tracking_error_lag0": mean("tracking_error_lag0"),
        "tracking_error_feasible": nanmean("tracking_error_feasible"),
        "tracking_error_lag0_feasible": nanmean("tracking_error_lag0_feasible"),
        "max_error": float(max(s.max_error for s in scores)),
        "limit_violations": int(sum(s.limit_violations for s in scores)),
        "nonfinite": int(sum(s.nonfinite for s in scores)),
        "plan_ms_mean": float(1000 * plans.mean()) if plans.size else 0.0,
        "plan_ms_p99": float(1000 * np.percentile(plans, 99)) if plans.size else 0.0,
        "episodes": list(episodes),
    }


def check_rates(rate_in: float, rate_out: float, delay_s: float = 0.0, jitter_s: float = 0.0) -> None:
    """Refuse rates that are not finite and > 0, an output slower than the input, negative delay or jitter."""
    for flag, value in (("--rate-in", rate_in), ("--rate-out", rate_out)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise ConfigError(f"{flag} must be a rate in Hz > 0, got {value!r}")
    if rate_out < rate_in:
        raise ConfigError(
            f"--rate-out {rate_out:g} Hz is below --rate-in {rate_in:g} Hz; the output (servo) rate "
            "must be at least the input rate"
        )
    for flag, value in (("--delay-ms", delay_s), ("--jitter-ms", jitter_s)):
        if not (math.isfinite(value) and value >= 0):
            raise ConfigError(f"{flag} must be a number >= 0, got {value * 1000.0!r}")


@dataclass
class StreamBenchmark:
    """Results of every method on every episode, plus the raw outputs for ``--dump`` and ``--plot``."""

    results: dict[str, dict]
    outputs: dict[tuple[str, int], FollowerRun]
    inputs: dict[int, InputStream]


def benchmark(
    episodes: list,
    methods: list[str],
    rate_in: float,
    rate_out: float,
    limits: JointLimits,
    joints: np.ndarray,
    delay_s: float = 0.0,
    jitter_s: float = 0.0,
    progress: bool = False,
    groups: Sequence[Sequence[int]] | None = None,
    inputs: dict[int, InputStream] | None = None,
    truths: dict[int, tuple[np.ndarray, np.ndarray]] | None = None,
) -> StreamBenchmark:
    """Run each method on each episode (``Episode`` objects with ``index``, ``times``, ``values``).

    ``inputs`` (per episode index) replaces the default re-sampling, e.g. for IK-solved pose streams.
    ``truths`` (per episode index, ``(times, values)``) are the true operator samples to score against when
    the inputs' own stamps are not the truth (arrival stamps, noise, loss); default: the recording at the
    inputs' stamps.
    """
    from tqdm import tqdm

    from uttg_collect.methods import make_follower

    check_rates(rate_in, rate_out, delay_s, jitter_s)
    if inputs is None:
        inputs = {ep.index: resample(ep.times, ep.values, rate_in, delay_s, jitter_s, seed=ep.index) for ep in episodes}
    elif delay_s or jitter_s:
        inputs = {k: delayed(v, delay_s, jitter_s, seed=k) for k, v in inputs.items()}
    results: dict[str, dict] = {}
    outputs: dict[tuple[str, int], FollowerRun] = {}
    bar = tqdm(total=len(methods) * len(episodes), disable=not progress, desc="stream", unit="episode")
    for method in methods:
        scores, plans = [], []
        for ep in episodes:
            follower = make_follower(method, limits, rate_in, rate_out, groups)
            start = limits.clip_position(ep.values[0])[0]
            stream = inputs[ep.index]
            run = run_follower(follower, stream, rate_out, start, float(ep.times[-1]))
            if truths is None:
                ref_t, ref_q = stream.stamps, reference_at(ep.times, ep.values, stream.stamps)
            else:
                ref_t, ref_q = truths[ep.index]
            scores.append(score_run(run, ref_t, ref_q, rate_out, limits, joints))
            plans.append(run.plan_seconds)
            outputs[(method, ep.index)] = run
            bar.update(1)
        results[method] = summarize(scores, plans, [ep.index for ep in episodes])
    bar.close()
    return StreamBenchmark(results=results, outputs=outputs, inputs=inputs)
