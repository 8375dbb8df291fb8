"""Bound study: the best *causal linear* up-sampler with a design delay D, scored with the project's metrics.

Why: the UTTG spline without active limits is a causal linear (periodically time-varying) map from the input
samples to the output. Fitting the best such map directly on the recordings tells which (MAV, jerk, latency,
error) combinations any causal linear method can reach, i.e. whether the issue-#2 operating points are
reachable at all and where the frontier lies.

The filter: output at phase p (p = 0 .. R-1, R = rate_out / rate_in) of input period k is
``y[k, p] = sum_i w[p, i] u[k - i]`` over the last ``taps`` input samples, DC gain 1 per phase, weights shared by
all joints (as the spline's are). Weights minimize, over all episodes and arm joints,

    mean((D2 y / dt^2)^2) + gamma * mean((D3 y / dt^3)^2) + beta * mean((y(t_i + D) - r_i)^2)

with r the raw input samples (what the metric compares against) or an offline smoothing spline of them
(``--target smooth``). Optionally a few IRLS passes turn the squared terms into the metric's absolute ones.
Each fitted filter is run on every episode and scored with ``uttg_collect.evaluation.stream.score_run``.

    uv run python scripts/study_causal_bound.py --input ../shared/data/aloha_transfer_cube_human_dev.npz
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy.interpolate import make_smoothing_spline

from uttg_collect.evaluation.recording import Episode, load_joint_stream
from uttg_collect.evaluation.stream import FollowerRun, reference_at, resample, score_run
from uttg_collect.kinematics.robot_config import load_robot


def history(u: np.ndarray, taps: int) -> np.ndarray:
    """(K, taps, J): row k holds u[k], u[k-1], ..., padded with u[0] before the start (a resting history)."""
    padded = np.concatenate([np.repeat(u[:1], taps - 1, axis=0), u], axis=0)
    idx = np.arange(len(u))[:, None] + (taps - 1) - np.arange(taps)[None, :]
    return padded[idx]


def design(u: np.ndarray, taps: int, ratio: int) -> np.ndarray:
    """(K*ratio, J, ratio*taps) regressors: output n = k*ratio + p depends on block p of the weights only."""
    h = history(u, taps)  # (K, taps, J)
    k_count, _, joints = h.shape
    x = np.zeros((k_count, ratio, joints, ratio * taps))
    for p in range(ratio):
        x[:, p, :, p * taps : (p + 1) * taps] = h.transpose(0, 2, 1)
    return x.reshape(k_count * ratio, joints, ratio * taps)


class Problem:
    """Episode data prepared once: regressors, targets, and the index of the scored window."""

    def __init__(
        self,
        episodes: list[Episode],
        joints: np.ndarray,
        rate_in: float,
        rate_out: float,
        taps: int,
        target: str,
        smooth_lam: float,
    ) -> None:
        self.ratio = int(round(rate_out / rate_in))
        self.taps = taps
        self.rate_in, self.rate_out = rate_in, rate_out
        self.items = []
        self._cache: dict[int, tuple] = {}
        for ep in episodes:
            stream = resample(ep.times, ep.values, rate_in)
            u = stream.values
            truth = reference_at(ep.times, ep.values, stream.stamps)
            arm = u[:, joints]
            if target == "smooth":
                t_in = stream.stamps
                ref = np.column_stack(
                    [make_smoothing_spline(t_in, arm[:, j], lam=smooth_lam)(t_in) for j in range(arm.shape[1])]
                )
            else:
                ref = truth[:, joints]
            x = design(arm, taps, self.ratio)  # (M, J, P)
            m = x.shape[0]
            # fit only where the history is real and away from the ends (the metric window is similar)
            first = max(taps, int(0.5 * rate_in))
            valid = np.zeros(m, bool)
            valid[first * self.ratio : m - int(0.5 * rate_in) * self.ratio] = True
            self.items.append((ep, stream, truth, x, ref, valid))

    def normal_equations(self, delay_steps: int, beta: float, gamma: float, weights=None):
        """Gram matrix and right-hand side of the quadratic objective (optionally IRLS-weighted)."""
        if weights is None:  # unweighted terms are cached: the sweep only re-weights them
            key = delay_steps
            if key not in self._cache:
                self._cache[key] = self._normal_terms(delay_steps, None)
            ga, gb, gt, rt = self._cache[key]
            return ga + gamma * gb + beta * gt, beta * rt
        ga, gb, gt, rt = self._normal_terms(delay_steps, weights)
        return ga + gamma * gb + beta * gt, beta * rt

    def _normal_terms(self, delay_steps: int, weights):
        size = self.ratio * self.taps
        ga, gb, gt, rhs = (np.zeros((size, size)), np.zeros((size, size)), np.zeros((size, size)), np.zeros(size))
        dt = 1.0 / self.rate_out
        for e, (_, _, _, x, ref, valid) in enumerate(self.items):
            m, joints, _ = x.shape
            d2 = (x[2:] - 2 * x[1:-1] + x[:-2]) / dt**2  # (m-2, J, P)
            d3 = (x[3:] - 3 * x[2:-1] + 3 * x[1:-2] - x[:-3]) / dt**3
            v2 = valid[1:-1]
            v3 = valid[1:-2]
            a = d2[v2].reshape(-1, size)
            b = d3[v3].reshape(-1, size)
            wa = np.ones(len(a)) if weights is None else weights[e][0]
            wb = np.ones(len(b)) if weights is None else weights[e][1]
            ga += (a * wa[:, None]).T @ a / len(a) / len(self.items)
            gb += (b * wb[:, None]).T @ b / len(b) / len(self.items)
            # tracking: output index k*ratio + delay_steps against ref[k]
            k = np.arange(len(ref))
            n = k * self.ratio + delay_steps
            ok = (n < m) & valid[np.minimum(n, m - 1)]
            xt = x[n[ok]].reshape(-1, size)
            rt = ref[k[ok]].reshape(-1)
            wt = np.ones(len(xt)) if weights is None else weights[e][2]
            gt += (xt * wt[:, None]).T @ xt / len(xt) / len(self.items)
            rhs += (xt * wt[:, None]).T @ rt / len(xt) / len(self.items)
        return ga, gb, gt, rhs

    def residual_weights(self, w: np.ndarray, delay_steps: int, eps: tuple[float, float, float]):
        """IRLS weights 1/max(|r|, eps) that turn each squared term into an absolute one."""
        dt = 1.0 / self.rate_out
        out = []
        for _, _, _, x, ref, valid in self.items:
            y = x @ w  # (m, J)
            m = len(y)
            d2 = np.diff(y, 2, axis=0) / dt**2
            d3 = np.diff(y, 3, axis=0) / dt**3
            k = np.arange(len(ref))
            n = k * self.ratio + delay_steps
            ok = (n < m) & valid[np.minimum(n, m - 1)]
            rt = (y[n[ok]] - ref[k[ok]]).reshape(-1)
            out.append(
                (
                    1.0 / np.maximum(np.abs(d2[valid[1:-1]]).reshape(-1), eps[0]),
                    1.0 / np.maximum(np.abs(d3[valid[1:-2]]).reshape(-1), eps[1]),
                    1.0 / np.maximum(np.abs(rt), eps[2]),
                )
            )
        return out

    def solve(self, delay_steps: int, beta: float, gamma: float, irls: int = 0) -> np.ndarray:
        """Weights (ratio*taps,) with DC gain 1 per phase (equality-constrained least squares, KKT)."""
        size = self.ratio * self.taps
        constraint = np.zeros((self.ratio, size))
        for p in range(self.ratio):
            constraint[p, p * self.taps : (p + 1) * self.taps] = 1.0
        weights = None
        w = None
        for _ in range(irls + 1):
            gram, rhs = self.normal_equations(delay_steps, beta, gamma, weights)
            scale = np.trace(gram) / size
            kkt = np.block([[gram / scale, constraint.T], [constraint, np.zeros((self.ratio, self.ratio))]])
            sol = np.linalg.solve(kkt, np.concatenate([rhs / scale, np.ones(self.ratio)]))
            w = sol[:size]
            weights = self.residual_weights(w, delay_steps, (0.05, 5.0, 2e-4))
        return w

    def score(self, w: np.ndarray, limits, joints: np.ndarray) -> dict:
        """Run the filter on every episode (all joints through it) and average the project's metrics."""
        scores = []
        for ep, stream, truth, _, _, _ in self.items:
            h = history(stream.values, self.taps)  # (K, taps, J_all)
            wp = w.reshape(self.ratio, self.taps)
            y = np.einsum("pi,kij->kpj", wp, h).reshape(-1, stream.values.shape[1])
            t0 = float(stream.stamps[0])
            ticks = t0 + np.arange(len(y)) / self.rate_out
            keep = ticks <= float(ep.times[-1]) + 1e-9
            run = FollowerRun(ticks[keep], y[keep], np.zeros(0), 0)
            scores.append(score_run(run, stream.stamps, truth, self.rate_out, limits, joints))
        keys = ("mav", "jerk_rms", "latency_ms", "tracking_error", "max_error")
        res = {k: float(np.mean([getattr(s, k) for s in scores])) for k in keys}
        res["max_error"] = float(max(s.max_error for s in scores))
        res["limit_violations"] = int(sum(s.limit_violations for s in scores))
        return res


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--input", type=Path, default=Path("../shared/data/aloha_transfer_cube_human_dev.npz"))
    parser.add_argument("--rate-in", type=float, default=25.0)
    parser.add_argument("--rate-out", type=float, default=200.0)
    parser.add_argument("--taps", type=int, default=12)
    parser.add_argument("--delays-ms", default="0,5,10,15,20,25,30,35,40,45,50,55,60")
    parser.add_argument("--betas", default="1e4,1e5,1e6,1e7,1e8,1e9")
    parser.add_argument("--gamma", type=float, default=0.0, help="weight of the jerk term")
    parser.add_argument("--irls", type=int, default=0, help="IRLS passes toward the absolute-value metrics")
    parser.add_argument("--target", choices=("raw", "smooth"), default="raw")
    parser.add_argument("--smooth-lam", type=float, default=1e-5)
    parser.add_argument("--episodes", type=int, default=None)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()

    robot = load_robot("aloha")
    limits = robot.action_limits()
    joints = np.asarray(robot.arm_indices)
    episodes = load_joint_stream(args.input)[: args.episodes]
    prob = Problem(episodes, joints, args.rate_in, args.rate_out, args.taps, args.target, args.smooth_lam)
    step_ms = 1000.0 / args.rate_out
    ident = np.zeros((prob.ratio, prob.taps))
    # the project's linear baseline as a filter: ramp from u[k-1] to u[k] over one input period
    for p in range(prob.ratio):
        ident[p, 0], ident[p, 1] = p / prob.ratio, 1 - p / prob.ratio
    linear = prob.score(ident.reshape(-1), limits, joints)
    print(f"linear-as-filter: {json.dumps(linear)}", flush=True)
    rows = []
    print(
        f"{'D ms':>5} {'beta':>8} {'MAV':>7} {'MAVr':>6} {'jerk':>7} {'jerkr':>6} {'lat ms':>7} {'err mrad':>8} {'max':>6}"
    )
    for d_ms in [float(x) for x in args.delays_ms.split(",")]:
        steps = int(round(d_ms / step_ms))
        for beta in [float(b) for b in args.betas.split(",")]:
            w = prob.solve(steps, beta, args.gamma, args.irls)
            r = prob.score(w, limits, joints)
            r.update(
                delay_ms=d_ms,
                beta=beta,
                mav_ratio=r["mav"] / linear["mav"],
                jerk_ratio=r["jerk_rms"] / linear["jerk_rms"],
            )
            rows.append(r)
            print(
                f"{d_ms:5.0f} {beta:8.0e} {r['mav']:7.3f} {r['mav_ratio']:6.3f} {r['jerk_rms']:7.0f} "
                f"{r['jerk_ratio']:6.3f} {r['latency_ms']:7.1f} {1000 * r['tracking_error']:8.2f} "
                f"{1000 * r['max_error']:6.1f}",
                flush=True,
            )
    if args.json:
        args.json.write_text(
            json.dumps(
                {
                    "linear": linear,
                    "rows": rows,
                    "args": vars(args) | {"input": str(args.input), "json": str(args.json)},
                },
                indent=1,
            )
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
