"""How far a replayed trajectory is from the recorded one, per joint (RMS and max over common frames)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def trajectory_deviation(replayed: np.ndarray, recorded: np.ndarray, names: Sequence[str], arm: Sequence[int]) -> dict:
    """``replayed`` vs ``recorded`` ``(F, A)``: per joint ``rms``/``max`` (rad for arm joints, normalized units
    for grippers) plus ``rms_arm``/``max_arm`` over the arm joints, on the first ``min(F1, F2)`` frames."""
    n = min(len(replayed), len(recorded))
    out: dict = {
        "frames_compared": int(n),
        "frames_replayed": int(len(replayed)),
        "frames_recorded": int(len(recorded)),
    }
    if n == 0:
        return out
    diff = np.abs(np.asarray(replayed[:n], float) - np.asarray(recorded[:n], float))
    names = list(names) or [f"joint_{j}" for j in range(diff.shape[1])]
    out["per_joint"] = {
        name: {"rms": float(np.sqrt(np.mean(diff[:, j] ** 2))), "max": float(diff[:, j].max())}
        for j, name in enumerate(names)
    }
    arm = list(arm)
    if arm:
        out["rms_arm"] = float(np.sqrt(np.mean(diff[:, arm] ** 2)))
        out["max_arm"] = float(diff[:, arm].max())
        out["worst_arm_joint"] = names[arm[int(np.argmax(diff[:, arm].max(axis=0)))]]
    return out
