"""Bound study: the best *speed-scheduled* causal linear up-sampler within a jerk budget, scored with the project's metrics.

Why: a speed-adaptive method (One Euro and the like) is a causal linear filter whose coefficients change with
the operator's speed. Giving each output sample of each joint the FIR of its speed class, with the class picked
by an *oracle* from the true speed in the recording, approximates from above what such adaptation can do with an
estimated speed (up to the bank's class count and filter length; One Euro itself is checked on the same axes).
``--classes 1`` is ``study_causal_bound.py``'s causal-LTI fit.

The filter: output n = k*R + p (phase p of input period k) of joint j is ``y[n, j] = sum_i W[c, p, i] u[k-i, j]``
with c = c(n, j) the class of the true speed |dq_j/dt| at the tick, DC gain 1 per (class, phase), weights shared
by the joints. ``--schedule hard`` uses the speed's bin; ``soft`` blends the filters of the two nearest class
nodes linearly in speed (the filter, and so the output, then changes continuously with the speed: a hard
switch between two filters whose outputs differ is a position step). The weights of all classes minimize one
objective over all episodes and arm joints,

    mean((D2 y / dt^2)^2) + gamma * mean((D3 y / dt^3)^2) + beta * mean(s_c * (y(t_i + D) - u_i)^2),

with s_c = (class speed / fastest class speed)^power (power 0: one beta for all). The differences run across
output samples of different classes, so the classes are fitted together (stacked regressors of size C*R*taps).
Optional IRLS passes turn the acceleration and tracking terms into the metrics' absolute values (the jerk term
stays squared: its metric is an RMS). Every fit is screened with a vectorized copy of ``score_run``'s metrics;
the fits on a frontier or behind a verdict are scored with ``uttg_collect.evaluation.stream.score_run`` itself.
The weights are fitted on the episodes they are scored on, so the frontier is optimistic. One Euro + linear
runs through the benchmark on the same episodes.

``--speed causal`` replaces the oracle by an estimate from the input samples the filter has at the tick (the
samples up to k = n // R, no later one): |backward difference| through a one-sided exponential (``ema``), the
same with a fast attack and a slow release (``ar``), or One Euro's speed estimate (``euro``). The nodes are
placed on the estimated speed as the oracle's are on its own. That bank is a method one could run.

    uv run python scripts/study_scheduled_bound.py --input <recordings.npz> --rate-in 25 --classes 1,3,5 \\
        --schedule hard,soft --json bound_25.json --png docs/bound_scheduled_25.png
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

# the Grams are many small products: BLAS threads cost more than they bring (10-30x here), and the study shares
# the machine
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from study_causal_bound import Problem, history

from uttg_collect import metrics
from uttg_collect.evaluation.recording import Episode, load_joint_stream
from uttg_collect.evaluation.stream import EDGE_S, MAX_LAG_S, FollowerRun, benchmark, score_run
from uttg_collect.kinematics.robot_config import load_robot
from uttg_collect.trajectory.limits import JointLimits

#: below this |dq/dt| [rad/s] a leader joint is at rest: one encoder count (1.5 mrad) over the central
#: difference's 40 ms is 0.038 rad/s, two counts 0.077 rad/s
REST_SPEED = 0.06
#: the IRLS floors of study_causal_bound (acceleration, jerk, tracking)
IRLS_EPS = (0.05, 5.0, 2e-4)
ONE_EURO = [f"oneeuro:min_cutoff={c:g}:beta={b:g}" for c in (0.3, 1.0, 3.0) for b in (4, 16, 64, 256)]


@dataclass(frozen=True)
class Target:
    """An operating point: latency, MAV and jerk as multiples of linear's."""

    name: str
    latency: float
    mav: float
    jerk: float


TARGETS = {
    25.0: [Target("smooth", 1.15, 0.8, 0.05), Target("fast", 0.6, 1.3, 0.15)],
    10.0: [Target("smooth", 1.15, 0.85, 0.05), Target("fast", 0.7, 1.4, 0.15)],
}


def oracle_speed(ep: Episode, ticks: np.ndarray, smooth_ms: float = 0.0) -> np.ndarray:
    """(len(ticks), J) true |dq/dt| at each tick: central differences of the native recording, optionally
    Gaussian-smoothed (sigma ``smooth_ms``, centred: an oracle may look ahead), interpolated to the ticks."""
    v = np.abs(np.gradient(ep.values, ep.times, axis=0))
    if smooth_ms > 0:
        from scipy.ndimage import gaussian_filter1d

        v = gaussian_filter1d(v, 1e-3 * smooth_ms / float(np.median(np.diff(ep.times))), axis=0, mode="nearest")
    return np.column_stack([np.interp(ticks, ep.times, v[:, j]) for j in range(v.shape[1])])


@dataclass(frozen=True)
class SpeedSource:
    """Where a bank's schedule speed comes from: the oracle (``kind="oracle"``, Gaussian ``sigma_ms``, centred) or
    an estimate from the input samples the up-sampler has at the tick (causal).

    Causal kinds: ``ema``, |backward difference of the samples| through a one-sided exponential (time constant
    ``tau_ms``); ``ar``, the same with attack ``tau_ms`` while the difference is above the estimate and release
    ``release_ms`` below it (rises fast, decays slowly: a move is seen early, a stop late); ``euro``, |dx_hat| of
    :class:`OneEuroFilter` (``min_cutoff``, ``beta``, ``d_cutoff``) fed the samples.
    """

    kind: str = "oracle"
    sigma_ms: float = 0.0
    tau_ms: float = 0.0
    release_ms: float = 0.0
    min_cutoff: float = 1.0
    beta: float = 64.0
    d_cutoff: float = 1.0

    @property
    def causal(self) -> bool:
        return self.kind != "oracle"

    @property
    def label(self) -> str:
        """Appended to the bank label ("" for the oracle, so the oracle banks keep their names)."""
        if self.kind == "ema":
            return f", ema {self.tau_ms:g} ms"
        if self.kind == "ar":
            return f", ar {self.tau_ms:g}/{self.release_ms:g} ms"
        if self.kind == "euro":
            return f", One Euro dx {self.min_cutoff:g}/{self.beta:g}/{self.d_cutoff:g}"
        return ""


def causal_speed(stamps: np.ndarray, values: np.ndarray, source: SpeedSource) -> np.ndarray:
    """(K, J) speed estimate after each input sample k, from samples 0..k only (0 at the first sample: the
    history before it is taken at rest, as the filters' is)."""
    if source.kind == "euro":
        from uttg_collect.trajectory.one_euro import OneEuroFilter

        euro = OneEuroFilter(source.min_cutoff, source.beta, source.d_cutoff)
        out = np.zeros(values.shape)
        for k, (t, x) in enumerate(zip(stamps, values)):
            euro(float(t), x)
            out[k] = np.abs(euro.speed)
        return out
    if source.kind not in ("ema", "ar"):
        raise ValueError(f"not a causal speed estimator: {source.kind!r}")
    dt = np.diff(stamps)
    diff = np.vstack([np.zeros((1, values.shape[1])), np.abs(np.diff(values, axis=0)) / dt[:, None]])
    attack = 1.0 - np.exp(-np.r_[0.0, dt] / (1e-3 * source.tau_ms))
    release = attack if source.kind == "ema" else 1.0 - np.exp(-np.r_[0.0, dt] / (1e-3 * source.release_ms))
    out = np.zeros(values.shape)
    est = np.zeros(values.shape[1])
    for k in range(len(values)):
        a = np.where(diff[k] > est, attack[k], release[k])
        est = est + a * (diff[k] - est)
        out[k] = est
    return out


def fast_score(run: FollowerRun, ref_t: np.ndarray, ref_q: np.ndarray, rate_out: float, joints: np.ndarray) -> dict:
    """``score_run``'s MAV, jerk RMS, latency and error for a uniform output grid, the 601-lag search vectorized
    and coarse-to-fine instead of one ``np.interp`` per lag and joint (about 100 times faster).

    Why: the sweep has thousands of fits; this screens them, and the fits behind a verdict (``--rescore frontier``:
    and every frontier point) are scored again with ``score_run`` itself (the two agree to rounding, which the
    study prints).
    """
    dt = 1.0 / rate_out
    lo, hi = ref_t[0] + EDGE_S, ref_t[-1] - EDGE_S
    in_window = (run.times >= lo) & (run.times <= hi)
    y = run.positions[in_window][:, joints]
    out_t = run.times[in_window]
    ref_mask = (ref_t >= lo) & (ref_t + MAX_LAG_S <= hi)
    r_t, r_q = ref_t[ref_mask], ref_q[ref_mask][:, joints]
    step = 0.0005
    lags = np.arange(0.0, MAX_LAG_S + 0.5 * step, step)

    def errors(lag: np.ndarray) -> np.ndarray:
        x = np.clip((r_t[None, :] + lag[:, None] - out_t[0]) / dt, 0.0, len(out_t) - 1.0)  # (L, N)
        i = np.minimum(np.floor(x).astype(int), len(out_t) - 2)
        f = (x - i)[..., None]
        return np.abs(y[i] + f * (y[i + 1] - y[i]) - r_q[None]).mean(axis=(1, 2))

    # coarse (every 10th lag) then every lag within two coarse steps of the coarse minimum: the mean error is
    # unimodal in the lag for these filters; the verdict fits are checked against score_run's full search
    err = np.full(len(lags), np.inf)
    err[::10] = errors(lags[::10])
    c = int(np.argmin(err))
    near = np.arange(max(c - 20, 0), min(c + 21, len(lags)))
    err[near] = errors(lags[near])
    k = int(np.argmin(err))
    edge = [i for i in (k - 1, k + 1) if 0 <= i < len(lags) and not np.isfinite(err[i])]
    if edge:  # not unimodal after all: the full search
        err = errors(lags)
        k = int(np.argmin(err))
    best = metrics.refined_minimum(lags, err, k, step)
    return {
        "mav": metrics.mav(y, dt),
        "jerk_rms": metrics.jerk_rms(y, dt),
        "latency_ms": 1000.0 * float(best),
        "tracking_error": float(errors(np.array([best]))[0]),
    }


def default_edges(speeds: np.ndarray, classes: int) -> list[float]:
    """A rest class below REST_SPEED, then equal-count bins of the moving samples (the pooled speeds are mostly
    zero or one encoder count per difference, so plain quantiles would give duplicate edges)."""
    if classes <= 1:
        return []
    moving = speeds[speeds > REST_SPEED]
    inner = np.quantile(moving, np.arange(1, classes - 1) / (classes - 1)) if classes > 2 else []
    return [REST_SPEED, *[float(x) for x in inner]]


class Term:
    """One quadratic term sum_rows w_row (sum_s a_s y[n_row + s, j_row] - target_row)^2, stored so its Gram
    over the stacked weights is exact and cheap.

    A row touches S+1 consecutive outputs; output n+s uses block idx = class * R + phase of the stacked weights
    and the input history h[(n+s) // R]. Rows are grouped by their tuple of blocks: a group's Gram is one small
    matmul, ((S+1)*taps)^2, added at the group's blocks (distinct, since R > S means distinct phases).
    """

    def __init__(self, h: np.ndarray, idx: np.ndarray, base: np.ndarray, target: np.ndarray, taps: int) -> None:
        order = np.argsort(_encode(idx), kind="stable")
        self.order = order
        self.members = np.zeros((0, 0))  # tracking rows: (N, C) class shares of the row's sample, in this order
        self.h = h[order]  # (N, (S+1)*G, taps): G = 1 (hard) or 2 (soft) blocks per sample, coefficients folded in
        self.idx = idx[order]  # (N, (S+1)*G)
        self.base = base[order]  # (N,) 1 / (rows of its episode * episodes)
        self.target = target[order]  # (N,)
        self.taps = taps
        keys = _encode(self.idx)
        starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
        self.bounds = list(zip(starts, np.r_[starts[1:], len(keys)]))
        offs = np.arange(taps)
        self.cols = [(self.idx[a][:, None] * taps + offs[None, :]).reshape(-1) for a, _ in self.bounds]

    def normal(self, size: int, weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Gram matrix and right-hand side of the term (IRLS ``weights`` per row, in this term's order)."""
        gram, rhs = np.zeros((size, size)), np.zeros(size)
        w = self.base if weights is None else self.base * weights
        flat = self.h.reshape(len(self.h), -1)
        for (a, b), cols in zip(self.bounds, self.cols):
            x = flat[a:b]
            xw = x * w[a:b, None]
            gram[np.ix_(cols, cols)] += xw.T @ x
            rhs[cols] += xw.T @ self.target[a:b]
        return gram, rhs

    def residual(self, blocks: np.ndarray) -> np.ndarray:
        """Per-row residual for the stacked weights ``blocks`` (C*R, taps)."""
        return np.einsum("nsi,nsi->n", self.h, blocks[self.idx]) - self.target


def _encode(idx: np.ndarray) -> np.ndarray:
    """One integer per row for its tuple of blocks (the rank of the tuple: no overflow for any bank size)."""
    if not idx.size:
        return np.zeros(len(idx), dtype=int)
    return np.unique(idx, axis=0, return_inverse=True)[1].reshape(-1)


class BankProblem(Problem):
    """The LTI study's episode data plus each output sample's speed class; the weights are a bank (C, R, taps)."""

    def __init__(
        self,
        episodes: list[Episode],
        joints: np.ndarray,
        rate_in: float,
        rate_out: float,
        taps: int,
    ) -> None:
        super().__init__(episodes, joints, rate_in, rate_out, taps, "raw", 1e-5)
        self.joints = joints
        # the dense LTI regressors are not needed: the bank's terms are built from the input history
        self.items = [(ep, s, t, x.shape[0], ref, valid) for ep, s, t, x, ref, valid in self.items]
        self._speeds: dict[SpeedSource, list[np.ndarray]] = {}
        self.edges: list[float] = []
        self.soft = False
        self.source = SpeedSource()
        self._terms: dict[tuple, Term] = {}
        self._grams: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    @property
    def classes(self) -> int:
        return len(self.edges) + 1

    def speed_of(self, source: SpeedSource) -> list[np.ndarray]:
        """Per episode (M, J_all): the schedule speed at each output tick, cached.

        A causal estimate at tick n = k*R + p is the one after input sample k = n // R, the newest sample the
        filter has at that tick (its history row ``h[n // R]``), so no later sample enters it.
        """
        if source not in self._speeds:
            if source.causal:
                self._speeds[source] = [
                    causal_speed(stream.stamps, stream.values, source)[np.arange(int(m)) // self.ratio]
                    for _, stream, _, m, _, _ in self.items
                ]
            else:
                self._speeds[source] = [
                    oracle_speed(ep, float(stream.stamps[0]) + np.arange(int(m)) / self.rate_out, source.sigma_ms)
                    for ep, stream, _, m, _, _ in self.items
                ]
        return self._speeds[source]

    @property
    def speeds(self) -> list[np.ndarray]:
        return self.speed_of(self.source)

    def pooled(self, source: SpeedSource) -> np.ndarray:
        """All arm-joint schedule speeds of all ticks, flat."""
        return np.concatenate([s[:, self.joints].reshape(-1) for s in self.speed_of(source)])

    def set_edges(self, edges: list[float], soft: bool = False, source: SpeedSource | None = None) -> None:
        """Switch the bank to these speed-bin edges (rad/s), hard bins or soft (blended) nodes, and the source of
        its speed (default: the raw oracle)."""
        self.edges = sorted(edges)
        self.soft = soft and len(self.edges) > 0
        self.source = source if (source is not None and self.edges) else SpeedSource()
        pooled = np.concatenate([s[:, self.joints].reshape(-1) for s in self.speeds])
        members = self.members(pooled)  # (N, C)
        mean = (members * pooled[:, None]).sum(axis=0) / np.maximum(members.sum(axis=0), 1e-12)
        self.class_speed = np.maximum(mean, 1e-3) / max(float(mean.max()), 1e-3)

    def class_weights(self, power: float) -> np.ndarray:
        """Tracking weight of each class, (mean class speed / the fastest class's)^power: power > 0 lets slow
        classes smooth (and lag) more than fast ones, where the latency metric does not see it."""
        return self.class_speed**power

    def assign(self, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Classes and shares of each speed, (..., G) each: hard bins give G = 1 (share 1); soft scheduling
        blends the two neighbouring nodes [0, *edges] linearly in speed (G = 2), so the filter, and with it the
        output, changes continuously with the speed instead of jumping at a bin edge."""
        if not self.soft:
            return np.searchsorted(np.asarray(self.edges), speed, side="right")[..., None], np.ones(speed.shape + (1,))
        nodes = np.asarray([0.0, *self.edges])
        lo = np.clip(np.searchsorted(nodes, speed, side="right") - 1, 0, len(nodes) - 2)
        f = np.clip((speed - nodes[lo]) / (nodes[lo + 1] - nodes[lo]), 0.0, 1.0)
        return np.stack([lo, lo + 1], axis=-1), np.stack([1.0 - f, f], axis=-1)

    def members(self, speed: np.ndarray) -> np.ndarray:
        """(..., C) share of every class in each speed's filter."""
        cls, share = self.assign(speed)
        out = np.zeros(speed.shape + (self.classes,))
        np.put_along_axis(out, cls, share, axis=-1)
        return out

    def blocks(self, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M, J, G) block index class * R + phase of every output sample, and the block's share."""
        cls, share = self.assign(speed)
        phase = np.arange(len(speed)) % self.ratio
        return cls * self.ratio + phase[:, None, None], share

    def key(self, kind: str, delay_steps: int = 0) -> tuple:
        return (tuple(self.edges), self.soft, self.source, kind, delay_steps if kind == "track" else 0)

    def term(self, kind: str, delay_steps: int = 0) -> Term:
        """The acceleration, jerk or tracking (at ``delay_steps``) term of the current bank, built once."""
        key = self.key(kind, delay_steps)
        if key in self._terms:
            return self._terms[key]
        dt = 1.0 / self.rate_out
        coefs = {
            "acc": np.array([1.0, -2.0, 1.0]) / dt**2,
            "jerk": np.array([-1.0, 3.0, -3.0, 1.0]) / dt**3,
            "track": np.array([1.0]),
        }[kind]
        hs, idxs, bases, targets, members = [], [], [], [], []
        for (_, stream, _, m, ref, valid), speed in zip(self.items, self.speeds):
            arm = stream.values[:, self.joints]
            h = history(arm, self.taps).transpose(0, 2, 1)  # (K, J, taps)
            blk, share = self.blocks(speed[:, self.joints])  # (M, J, G)
            rows_j, g = arm.shape[1], blk.shape[2]
            if kind == "track":
                k = np.arange(len(ref))
                n = k * self.ratio + delay_steps
                ok = (n < m) & valid[np.minimum(n, m - 1)]
                start, tgt = n[ok], ref[k[ok]].reshape(-1)
                members.append(self.members(speed[start][:, self.joints]).reshape(-1, self.classes))
            else:
                span = len(coefs)
                start = np.flatnonzero(valid[1 : m - span + 2])  # the LTI study's valid[1:-1] / valid[1:-2]
                tgt = np.zeros(len(start) * rows_j)
            samples = start[:, None] + np.arange(len(coefs))[None, :]  # (rows, S+1)
            hh = h[samples // self.ratio] * coefs[None, :, None, None]  # (rows, S+1, J, taps)
            hh = hh[:, :, :, None, :] * share[samples][..., None]  # (rows, S+1, J, G, taps)
            hs.append(hh.transpose(0, 2, 1, 3, 4).reshape(-1, len(coefs) * g, self.taps))
            idxs.append(blk[samples].transpose(0, 2, 1, 3).reshape(-1, len(coefs) * g))
            rows = len(start) * rows_j
            bases.append(np.full(rows, 1.0 / rows / len(self.items)))
            targets.append(tgt)
        t = Term(np.concatenate(hs), np.concatenate(idxs), np.concatenate(bases), np.concatenate(targets), self.taps)
        if members:
            t.members = np.concatenate(members)[t.order]
        self._terms[key] = t
        return t

    def track_scale(self, delay_steps: int, power: float) -> np.ndarray | None:
        """Per-row tracking weight: the class weights blended by the row's output sample's shares (None: all 1)."""
        if power == 0 or self.classes == 1:
            return None
        return self.term("track", delay_steps).members @ self.class_weights(power)

    def bank_normal(self, delay_steps: int, beta: float, gamma: float, power: float = 0.0, weights=None):
        """Gram and rhs of the whole objective; unweighted term Grams are cached (the sweep re-uses them)."""
        size = self.classes * self.ratio * self.taps
        scale = self.track_scale(delay_steps, power)
        parts = []
        for i, kind in enumerate(("acc", "jerk", "track")):
            term = self.term(kind, delay_steps)
            track = scale if kind == "track" else None
            reweight = None if weights is None else weights[i]
            if reweight is None:
                key = (*self.key(kind, delay_steps), power if kind == "track" else 0)
                if key not in self._grams:
                    self._grams[key] = term.normal(size, track)
                parts.append(self._grams[key])
            else:
                parts.append(term.normal(size, reweight if track is None else reweight * track))
        (ga, _), (gb, _), (gt, rt) = parts
        return ga + gamma * gb + beta * gt, beta * rt

    def solve_bank(self, delay_steps: int, beta: float, gamma: float, irls: int = 0, power: float = 0.0) -> np.ndarray:
        """Stacked weights (C*R*taps,) with DC gain 1 per (class, phase): equality-constrained LS via KKT."""
        blocks = self.classes * self.ratio
        size = blocks * self.taps
        constraint = np.kron(np.eye(blocks), np.ones((1, self.taps)))
        weights = None
        w: np.ndarray = np.zeros(size)
        for _ in range(irls + 1):
            gram, rhs = self.bank_normal(delay_steps, beta, gamma, power, weights)
            scale = np.trace(gram) / size
            gram = gram / scale
            empty = np.diag(gram) == 0  # a (class, phase) no sample uses: any weights do, take the mean
            gram[empty, empty] = 1.0
            kkt = np.block([[gram, constraint.T], [constraint, np.zeros((blocks, blocks))]])
            w = np.linalg.solve(kkt, np.concatenate([rhs / scale, np.ones(blocks)]))[:size]
            wb = w.reshape(blocks, self.taps)
            weights = [
                1.0 / np.maximum(np.abs(self.term("acc").residual(wb)), IRLS_EPS[0]),
                None,  # jerk stays squared: its metric is an RMS
                1.0 / np.maximum(np.abs(self.term("track", delay_steps).residual(wb)), IRLS_EPS[2]),
            ]
        return w

    def outputs(self, w: np.ndarray):
        """Yield (episode, stream, truth, run) of the bank on every episode, all joints by their own classes."""
        wb = w.reshape(self.classes * self.ratio, self.taps)
        for (ep, stream, truth, m, _, _), speed in zip(self.items, self.speeds):
            h = history(stream.values, self.taps)  # (K, taps, J_all)
            blk, share = self.blocks(speed)  # (M, J_all, G)
            hn = h[np.arange(int(m)) // self.ratio]  # (M, taps, J_all)
            y = np.einsum("njg,njgi,nij->nj", share, wb[blk], hn)
            ticks = float(stream.stamps[0]) + np.arange(int(m)) / self.rate_out
            keep = ticks <= float(ep.times[-1]) + 1e-9
            yield ep, stream, truth, FollowerRun(ticks[keep], y[keep], np.zeros(0), 0)

    def score_bank(self, w: np.ndarray, limits: JointLimits) -> dict:
        """The project's metrics (``score_run``) of the bank, averaged over episodes as the LTI study does."""
        scores = [
            score_run(run, stream.stamps, truth, self.rate_out, limits, self.joints)
            for _, stream, truth, run in self.outputs(w)
        ]
        keys = ("mav", "jerk_rms", "latency_ms", "tracking_error")
        res = {k: float(np.mean([getattr(s, k) for s in scores])) for k in keys}
        res["max_error"] = float(max(s.max_error for s in scores))
        res["limit_violations"] = int(sum(s.limit_violations for s in scores))
        return res

    def screen_bank(self, w: np.ndarray) -> dict:
        """``fast_score`` averaged over episodes: what the sweep ranks fits by."""
        scores = [
            fast_score(run, stream.stamps, truth, self.rate_out, self.joints)
            for _, stream, truth, run in self.outputs(w)
        ]
        return {k: float(np.mean([s[k] for s in scores])) for k in scores[0]}


def ratios(r: dict, linear: dict) -> None:
    """Add MAV and jerk as multiples of linear's."""
    r["mav_ratio"] = r["mav"] / linear["mav"]
    r["jerk_ratio"] = r["jerk_rms"] / linear["jerk_rms"]


def frontier_rows(rows: list[dict], jerk_budget: float) -> list[dict]:
    """The fits within ``jerk_budget`` (× linear's jerk RMS) that no faster fit beats on MAV, by latency."""
    front, best = [], math.inf
    for r in sorted((r for r in rows if r["jerk_ratio"] <= jerk_budget), key=lambda r: r["latency_ms"]):
        if r["mav_ratio"] < best:
            front.append(r)
            best = r["mav_ratio"]
    return front


def envelope(rows: list[dict], jerk_budget: float) -> list[tuple[float, float]]:
    """Lower envelope (latency ms, MAV ratio) of the fits within ``jerk_budget``."""
    return [(r["latency_ms"], r["mav_ratio"]) for r in frontier_rows(rows, jerk_budget)]


def verdicts(rows: list[dict], targets: list[Target], linear: dict, banks: list[str]) -> list[dict]:
    """Per operating point and bank: the lowest MAV ratio at the target latency within the jerk budget,
    and the smallest latency at which the target MAV ratio is reached within it (measured fits only)."""
    out = []
    for tg in targets:
        lat_max = tg.latency * linear["latency_ms"]
        for bank in banks:
            ok = [r for r in rows if r["bank"] == bank and r["jerk_ratio"] <= tg.jerk]
            at_lat = [r for r in ok if r["latency_ms"] <= lat_max]
            at_mav = [r for r in ok if r["mav_ratio"] <= tg.mav]
            best = min(at_lat, key=lambda r: r["mav_ratio"], default=None)
            fastest = min(at_mav, key=lambda r: r["latency_ms"], default=None)
            out.append(
                {
                    "target": tg.name,
                    "bank": bank,
                    "latency_max_ms": lat_max,
                    "mav_target": tg.mav,
                    "jerk_budget": tg.jerk,
                    "best_mav_ratio": best["mav_ratio"] if best else None,
                    "best": best,
                    "latency_for_mav_ms": fastest["latency_ms"] if fastest else None,
                    "fastest": fastest,
                    "reachable": bool(best and best["mav_ratio"] <= tg.mav),
                }
            )
    return out


def report(verdict: list[dict]) -> None:
    """One line per operating point and bank."""
    for v in verdict:
        best, fast = v["best_mav_ratio"], v["latency_for_mav_ms"]
        print(
            f"{v['target']:>6} {v['bank']:>7}: jerk <= {v['jerk_budget']:g} x, latency <= {v['latency_max_ms']:.0f} ms: "
            f"lowest MAV {'-' if best is None else f'{best:.3f}'} x; MAV <= {v['mav_target']:g} x needs "
            f"{'-' if fast is None else f'{fast:.1f}'} ms"
        )


def merge(paths: list[Path], out: Path | None, png: Path | None, episodes: int | str) -> int:
    """Combine the JSONs of runs over different banks (same recordings, rate and episodes): verdicts, one PNG.

    Why: a bank's sweep takes minutes to an hour; run one bank per invocation and draw them together.
    """
    runs = [json.loads(p.read_text()) for p in paths]
    first = runs[0]
    for p, r in zip(paths, runs):
        same = r["args"]["rate_in"] == first["args"]["rate_in"] and r["args"]["episodes"] == first["args"]["episodes"]
        if not same or abs(r["linear"]["mav"] - first["linear"]["mav"]) > 1e-12:
            raise SystemExit(f"{p}: another rate, episode set or recording than {paths[0]}")
    rows = [row for r in runs for row in r["rows"]]
    euro: dict[str, dict] = next((r["one_euro"] for r in runs if r["one_euro"]), {})
    banks = {k: v for r in runs for k, v in r["banks"].items()}
    rate, taps = first["args"]["rate_in"], first["taps"]
    verdict = verdicts(rows, TARGETS.get(rate, []), first["linear"], list(banks))
    report(verdict)
    if out:
        merged = {"linear": first["linear"], "one_euro": euro, "banks": banks, "taps": taps, "rows": rows}
        merged |= {"verdicts": verdict, "seconds": sum(r["seconds"] for r in runs), "merged": [str(p) for p in paths]}
        out.write_text(json.dumps(merged, indent=1))
    if png:
        title = (
            f"{episodes} dev episodes, {rate:g} Hz in, {first['args']['rate_out']:g} Hz out, {taps} taps "
            "(fitted and scored on the same episodes)"
        )
        plot(png, title, rows, euro, TARGETS.get(rate, []), first["linear"])
    return 0


def plot(path: Path, title: str, rows: list[dict], euro: dict[str, dict], targets: list[Target], linear: dict) -> None:
    """MAV ratio against latency, one panel per jerk budget: LTI and scheduled frontiers, One Euro, target boxes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    budgets = sorted({t.jerk for t in targets}) + [math.inf]
    banks = list(dict.fromkeys(r["bank"] for r in rows))
    palette = ["C0", "C1", "C4", "C5", "C6", "C8", "C9"]  # C2: the target boxes, C3: One Euro
    fig, axes = plt.subplots(1, len(budgets), figsize=(5.2 * len(budgets), 4.6), sharey=True)
    for ax, budget in zip(np.atleast_1d(axes), budgets):
        for k, bank in enumerate(banks):
            front = envelope([r for r in rows if r["bank"] == bank], budget)
            if front:
                x, y = zip(*front)
                lti = bank.startswith("LTI")
                label = f"causal-LTI frontier{bank[3:]}" if lti else f"scheduled frontier, {bank}"
                ax.plot(
                    x,
                    y,
                    "--" if lti else "-o",
                    color=("k" if bank == "LTI" else "0.55") if lti else palette[k % len(palette)],
                    lw=1.4,
                    ms=3,
                    label=label,
                )
        for name, r in euro.items():
            inside = r["jerk_ratio"] <= budget
            ax.plot(
                [r["latency_ms"]],
                [r["mav_ratio"]],
                "o" if inside else "x",
                color="C3",
                ms=5,
                label=None if name != next(iter(euro)) else "One Euro + linear" + ("" if inside else " (over budget)"),
            )
        for tg in targets:
            if tg.jerk == budget:
                lat = tg.latency * linear["latency_ms"]
                ax.add_patch(Rectangle((0, 0), lat, tg.mav, fill=False, ec="C2", lw=1.5, ls=":"))
                ax.annotate(f"{tg.name} target", (lat, tg.mav), textcoords="offset points", xytext=(-60, 4), fontsize=8)
        ax.plot([linear["latency_ms"]], [1.0], "s", color="C7", ms=6, label="linear")
        ax.set_title(f"jerk ≤ {budget:g} × linear" if math.isfinite(budget) else "no jerk budget", fontsize=10)
        ax.set_xlabel("latency [ms]")
        ax.set_xlim(0, 3.0 * linear["latency_ms"])
        ax.set_ylim(0.3, 2.0)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    np.atleast_1d(axes)[0].set_ylabel("MAV × linear")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def floats(text: str) -> list[float]:
    return [float(x) for x in text.split(",") if x.strip()]


def causal_sources(args: argparse.Namespace) -> list[SpeedSource]:
    """The causal speed estimators of ``--speed-estimator`` and their parameters, one bank each."""
    out = []
    for kind in (x.strip() for x in args.speed_estimator.split(",") if x.strip()):
        if kind == "ema":
            out += [SpeedSource("ema", tau_ms=t) for t in floats(args.speed_tau_ms)]
        elif kind == "ar":
            out += [
                SpeedSource("ar", tau_ms=t, release_ms=r)
                for t in floats(args.speed_tau_ms)
                for r in floats(args.speed_release_ms)
            ]
        elif kind == "euro":
            for spec in (x for x in args.speed_euro.split(",") if x.strip()):
                params = {k: float(v) for k, v in (kv.split("=") for kv in spec.split(":"))}
                out.append(SpeedSource("euro", **params))
        else:
            raise SystemExit(f"--speed-estimator: unknown estimator {kind!r} (ema, ar, euro)")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--input", type=Path, help="joint recording .npz (timestamp, action, ...)")
    parser.add_argument("--rate-in", type=float, default=25.0)
    parser.add_argument("--rate-out", type=float, default=200.0)
    parser.add_argument("--taps", type=int, default=None, help="input samples per filter (default ~0.5 s)")
    parser.add_argument("--classes", default="1,3,5", help="speed-class counts to fit (1 = the LTI study)")
    parser.add_argument(
        "--schedule",
        default="hard",
        help="hard (the bin's filter), soft (blend of the two nearest class filters by speed), or both: hard,soft",
    )
    parser.add_argument(
        "--speed-edges",
        default=None,
        help=f"bin edges [rad/s] of every bank but the LTI one (--classes 1), e.g. 0.06,0.23 (default per class "
        f"count: rest below {REST_SPEED}, then equal-count bins of the moving samples; soft: nodes 0 and the edges)",
    )
    parser.add_argument(
        "--hard-smooth-ms", type=float, default=0.0, help="Gaussian sigma of the hard banks' oracle speed (0: raw)"
    )
    parser.add_argument(
        "--soft-smooth-ms",
        type=float,
        default=400.0,
        help="Gaussian sigma of the soft banks' oracle speed (centred: the oracle sees the motion around the tick)",
    )
    parser.add_argument(
        "--speed",
        choices=("oracle", "causal"),
        default="oracle",
        help="schedule speed: the oracle's (true, look-ahead) or an estimate from the input samples at the tick",
    )
    parser.add_argument(
        "--speed-estimator",
        default="ema",
        help="causal estimators to sweep, one bank each: ema (|backward difference|, one-sided exponential), "
        "ar (the same, attack --speed-tau-ms, release --speed-release-ms), euro (One Euro's |dx_hat|)",
    )
    parser.add_argument(
        "--speed-tau-ms", default="80", help="ema time constants / ar attack time constants [ms], one bank each"
    )
    parser.add_argument("--speed-release-ms", default="320", help="ar release time constants [ms], one bank each")
    parser.add_argument(
        "--speed-euro",
        default="min_cutoff=1:beta=64",
        help="One Euro settings of the euro estimator (d_cutoff 1 Hz unless given), comma-separated, one bank each",
    )
    parser.add_argument("--delays-ms", default=None, help="design delays (default 0 .. 2.5 input periods)")
    parser.add_argument("--betas", default="1e4,1e5,1e6,1e7,1e8")
    parser.add_argument("--gammas", default="0,1e-6,1e-5,1e-4", help="weights of the jerk term")
    parser.add_argument(
        "--powers",
        default="0,2",
        help="class tracking weight (mean class speed / fastest class's)^power, per fit (0: one beta for all)",
    )
    parser.add_argument("--irls", default="0,2", help="IRLS passes toward the absolute-value metrics, per fit")
    parser.add_argument("--one-euro", default=",".join(ONE_EURO), help="One Euro specs to place (empty: none)")
    parser.add_argument(
        "--rescore",
        choices=("verdicts", "frontier"),
        default="verdicts",
        help="which screened fits to score again with score_run (the screen agrees with it to rounding)",
    )
    parser.add_argument(
        "--exact-all", action="store_true", help="score every fit with score_run (default: only the frontier's)"
    )
    parser.add_argument("--episodes", type=int, default=None, help="use only the first N episodes")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--png", type=Path, default=None)
    parser.add_argument("--tag", default="", help="appended to the bank labels, e.g. ', 10 taps'")
    parser.add_argument(
        "--merge",
        type=Path,
        nargs="+",
        default=None,
        help="no fitting: combine these --json outputs (one bank each) into --json and --png",
    )
    args = parser.parse_args()
    if args.merge:
        count = len(load_joint_stream(args.input)[: args.episodes]) if args.input else "all"
        return merge(args.merge, args.json, args.png, count)
    if args.input is None:
        parser.error("--input is required (unless --merge)")

    begin = time.perf_counter()
    robot = load_robot("aloha")
    limits, joints = robot.action_limits(), np.asarray(robot.arm_indices)
    episodes = load_joint_stream(args.input)[: args.episodes]
    taps = args.taps or int(math.ceil(0.48 * args.rate_in))
    prob = BankProblem(episodes, joints, args.rate_in, args.rate_out, taps)
    step_ms = 1000.0 / args.rate_out
    period_ms = 1000.0 / args.rate_in
    delays = (
        floats(args.delays_ms) if args.delays_ms else [step_ms * s for s in range(int(2.5 * period_ms / step_ms) + 1)]
    )
    causal = causal_sources(args) if args.speed == "causal" else []
    banks: dict[str, tuple[list[float], bool, SpeedSource]] = {}  # label -> (edges, soft, speed source)
    for c in (int(x) for x in args.classes.split(",")):
        for schedule in args.schedule.split(","):
            soft = schedule == "soft"
            oracle = SpeedSource(sigma_ms=args.soft_smooth_ms if soft else args.hard_smooth_ms)
            for source in causal or [oracle]:
                if c == 1:
                    edges = []
                else:  # causal: the nodes from the estimated speed, as the oracle's from its own
                    edges = floats(args.speed_edges) if args.speed_edges else default_edges(prob.pooled(source), c)
                label = ("LTI" if not edges else f"{len(edges) + 1} {schedule}{source.label}") + args.tag
                banks.setdefault(label, (edges, soft and bool(edges), source if edges else SpeedSource()))
    shares = {}
    for label, (edges, soft, source) in banks.items():
        prob.set_edges(edges, soft, source)
        shares[label] = prob.members(prob.pooled(prob.source)).mean(axis=0)
        speed = f"speed sigma {source.sigma_ms:g} ms" if not source.causal else f"causal speed{source.label}"
        print(
            f"{label}: edges {[round(x, 3) for x in edges]} rad/s ({speed}), "
            f"class shares {np.round(shares[label], 3).tolist()}"
        )

    prob.set_edges([])
    ident = np.zeros((prob.ratio, taps))  # linear interpolation as a filter: u[k-1] -> u[k] over one period
    for p in range(prob.ratio):
        ident[p, 0], ident[p, 1] = p / prob.ratio, 1 - p / prob.ratio
    linear = prob.score_bank(ident.reshape(-1), limits)
    print(f"linear-as-filter: {json.dumps(linear)}", flush=True)

    euro: dict[str, dict] = {}
    specs = [s for s in args.one_euro.split(",") if s]
    if specs:
        res = benchmark(episodes, specs, args.rate_in, args.rate_out, limits, joints, groups=robot.actuator_groups)
        for name, r in res.results.items():
            euro[name] = {
                k: r[k] for k in ("mav", "jerk_rms", "latency_ms", "tracking_error", "max_error", "limit_violations")
            }
            euro[name].update(mav_ratio=r["mav"] / linear["mav"], jerk_ratio=r["jerk_rms"] / linear["jerk_rms"])
            print(
                f"{name}: MAV {euro[name]['mav_ratio']:.3f} x, jerk {euro[name]['jerk_ratio']:.3f} x, "
                f"latency {r['latency_ms']:.1f} ms",
                flush=True,
            )
    print(f"setup {time.perf_counter() - begin:.0f} s", flush=True)

    rows: list[dict] = []
    fits: list[np.ndarray] = []
    print(
        f"{'bank':>7} {'D ms':>5} {'beta':>6} {'gamma':>6} {'irls':>4} {'pow':>4} {'MAVr':>6} {'jerkr':>6} "
        f"{'lat ms':>7} {'err mrad':>8}"
    )
    for label, (edges, soft, source) in banks.items():
        prob.set_edges(edges, soft, source)
        powers = floats(args.powers) if edges else [0.0]
        for d_ms in delays:
            steps = int(round(d_ms / step_ms))
            for gamma in floats(args.gammas):
                for beta in floats(args.betas):
                    for irls, power in ((i, pw) for i in (int(x) for x in args.irls.split(",")) for pw in powers):
                        w = prob.solve_bank(steps, beta, gamma, irls, power)
                        r = prob.score_bank(w, limits) if args.exact_all else prob.screen_bank(w)
                        r.update(
                            bank=label,
                            classes=len(edges) + 1,
                            soft=soft,
                            speed_sigma_ms=prob.source.sigma_ms,
                            speed=asdict(prob.source),
                            edges=edges,
                            delay_ms=d_ms,
                            beta=beta,
                            gamma=gamma,
                            irls=irls,
                            power=power,
                            scored="score_run" if args.exact_all else "screen",
                        )
                        ratios(r, linear)
                        rows.append(r)
                        fits.append(w)
                        print(
                            f"{label:>7} {d_ms:5.0f} {beta:6.0e} {gamma:6.0e} {irls:4d} {power:4g} {r['mav_ratio']:6.3f} "
                            f"{r['jerk_ratio']:6.3f} {r['latency_ms']:7.1f} {1000 * r['tracking_error']:8.2f}",
                            flush=True,
                        )
    targets = TARGETS.get(args.rate_in, [])
    budgets = sorted({t.jerk for t in targets} | {math.inf})
    # every fit a verdict (and with --rescore frontier, a frontier) rests on is scored with score_run itself
    deviation = 0.0
    while True:
        verdict = verdicts(rows, targets, linear, list(banks))
        wanted = {id(v[k]) for v in verdict for k in ("best", "fastest") if v[k] is not None}
        if args.rescore == "frontier":
            for label in banks:
                mine = [r for r in rows if r["bank"] == label]
                for budget in budgets:
                    wanted |= {id(r) for r in frontier_rows(mine, budget)}
        todo = [i for i, r in enumerate(rows) if id(r) in wanted and r["scored"] == "screen"]
        if not todo:
            break
        for i in todo:
            r = rows[i]
            prob.set_edges(r["edges"], r["soft"], SpeedSource(**r["speed"]))
            exact = prob.score_bank(fits[i], limits)
            deviation = max(deviation, abs(exact["latency_ms"] - r["latency_ms"]), abs(exact["mav"] - r["mav"]))
            r.update(exact, scored="score_run", screen_latency_ms=r["latency_ms"])
            ratios(r, linear)
    print(
        f"re-scored {sum(r['scored'] == 'score_run' for r in rows)} fits with score_run; largest "
        f"difference to the screen: {deviation:.2e} (ms or rad/s^2)"
    )
    report(verdict)
    seconds = time.perf_counter() - begin
    print(f"total {seconds:.0f} s")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(
            json.dumps(
                {
                    "linear": linear,
                    "one_euro": euro,
                    "banks": {
                        k: {
                            "edges": e,
                            "soft": s,
                            "speed_sigma_ms": src.sigma_ms,
                            "speed": asdict(src),
                            "shares": shares[k].tolist(),
                        }
                        for k, (e, s, src) in banks.items()
                    },
                    "taps": taps,
                    "rows": rows,
                    "verdicts": verdict,
                    "seconds": seconds,
                    "args": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
                },
                indent=1,
            )
        )
    if args.png:
        plot(
            args.png,
            f"{len(episodes)} dev episodes, {args.rate_in:g} Hz in, {args.rate_out:g} Hz out, {taps} taps "
            "(fitted and scored on the same episodes)",
            rows,
            euro,
            targets,
            linear,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
