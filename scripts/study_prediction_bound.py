"""Bound study for the predictor: how much of the error of a delay can any causal linear predictor remove?

Why: the predictor-under-delay target (issue #7) asks for >= 40 % less error at lag 0. This separates the two
things that could stand in the way. For each horizon h it fits, on the recordings themselves, the best linear
predictor of the operator h ahead from the last N samples at the input rate (weights shared by all arm joints,
mean absolute error via IRLS), and compares it with holding the newest sample (what a follower without a
predictor does). If the best predictor removes far more than 40 %, prediction is not the limit; the cost of
feeding its jolts through a smooth, limited plan (MAV) is.

    uv run python scripts/study_prediction_bound.py --input ../shared/data/aloha_transfer_cube_human_dev.npz
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from uttg_collect.evaluation.recording import load_joint_stream
from uttg_collect.kinematics.robot_config import load_robot


def samples(episodes, joints: np.ndarray, rate_in: float, horizon: float, taps: int) -> tuple[np.ndarray, np.ndarray]:
    """(rows, taps - 1) past increments relative to the newest sample, and (rows,) the future increment."""
    past, future = [], []
    period = 1.0 / rate_in
    for ep in episodes:
        t = np.arange(ep.times[0], ep.times[-1] - horizon, period)
        u = np.column_stack([np.interp(t, ep.times, ep.values[:, j]) for j in joints])
        ahead = np.column_stack([np.interp(t + horizon, ep.times, ep.values[:, j]) for j in joints])
        for k in range(taps - 1, len(t)):
            window = u[k - taps + 1 : k + 1][::-1]  # newest first
            past.append((window[1:] - window[0]).T)
            future.append(ahead[k] - window[0])
    return np.concatenate(past), np.concatenate(future)


def best_linear_predictor(past: np.ndarray, future: np.ndarray, passes: int = 5) -> np.ndarray:
    """Weights minimizing mean |future - past @ w| (least squares, then IRLS toward the L1 fit)."""
    w = np.linalg.lstsq(past, future, rcond=None)[0]
    for _ in range(passes):
        scale = 1.0 / np.sqrt(np.abs(future - past @ w) + 1e-4)
        w = np.linalg.lstsq(past * scale[:, None], future * scale, rcond=None)[0]
    return w


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--input", required=True, type=Path)
    parser.add_argument("--rate-in", type=float, default=25.0)
    parser.add_argument("--horizons-ms", default="40,80,120,160")
    parser.add_argument("--taps", default="2,4,8", help="input samples the predictor sees")
    args = parser.parse_args()
    robot = load_robot("aloha")
    episodes = load_joint_stream(args.input)
    joints = np.asarray(robot.arm_indices)
    print("| horizon [ms] | samples seen | hold error [mrad] | best linear predictor [mrad] | reduction |")
    print("|---|---|---|---|---|")
    for h_ms in (float(h) for h in args.horizons_ms.split(",")):
        for taps in (int(n) for n in args.taps.split(",")):
            past, future = samples(episodes, joints, args.rate_in, h_ms / 1000.0, taps)
            w = best_linear_predictor(past, future)
            hold, best = np.mean(np.abs(future)), np.mean(np.abs(future - past @ w))
            print(f"| {h_ms:g} | {taps} | {1e3 * hold:.2f} | {1e3 * best:.2f} | {100 * (1 - best / hold):.0f} % |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
