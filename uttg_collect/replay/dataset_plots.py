"""PNG figures of a dataset report: the worst episode joint by joint, and the spread of per-episode figures."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uttg_collect.replay.dataset_report import DatasetReport
from uttg_collect.replay.layout import ActionLayout

#: histogram panels: figure key -> (axis label with unit, threshold key in report.scales or None)
HISTOGRAMS: dict[str, str] = {
    "action_mav": "MAV of the action at the dataset fps [rad/s²]",
    "action_jerk_rms": "jerk RMS of the action at the dataset fps [rad/s³]",
    "command_jerk_rms": "jerk RMS of the output-rate command [rad/s³]",
    "latency_ms": "latency operator input → command [ms]",
    "tracking_error_mrad": "tracking error at that latency [mrad]",
    "state_error_mrad": "mean |measured − commanded| [mrad]",
    "ik_pos_err_mm_p95": "IK position residual, 95th percentile [mm]",
    "input_dropped": "dropped operator inputs [samples]",
}
FLAG_COLOR, OK_COLOR = "tab:red", "tab:blue"


@dataclass(frozen=True)
class EpisodeSeries:
    """Time series of one episode for the joint plot."""

    index: int
    frame_t: np.ndarray  # (F,)
    state: np.ndarray  # (F, A)
    action: np.ndarray  # (F, A)
    command_t: np.ndarray | None = None  # (M,)
    command_q: np.ndarray | None = None  # (M, A)
    input_t: np.ndarray | None = None  # (K,)
    input_q: np.ndarray | None = None  # (K, A) joint targets (after IK for pose inputs)
    input_label: str = "operator input"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_episode_joints(path: Path, series: EpisodeSeries, layout: ActionLayout, title: str) -> None:
    """One panel per action entry: operator input (markers), command (line), measured state (dashed)."""
    plt = _pyplot()
    n = len(layout.names) or series.state.shape[1]
    cols = 2 if n > 4 else 1
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.5 * cols, 1.9 * rows + 1.0), sharex=True, squeeze=False)
    for j in range(rows * cols):
        ax = axes[j % rows][j // rows]
        if j >= n:
            ax.set_visible(False)
            continue
        name = layout.names[j] if layout.names else f"joint {j}"
        if series.input_t is not None and series.input_q is not None and len(series.input_t):
            ax.plot(series.input_t, series.input_q[:, j], "o", ms=2.5, color="tab:orange", label=series.input_label)
        if series.command_t is not None and series.command_q is not None:
            ax.plot(
                series.command_t, series.command_q[:, j], "-", lw=1.0, color="tab:blue", label="command (output rate)"
            )
        else:
            ax.plot(
                series.frame_t, series.action[:, j], "-", lw=1.0, color="tab:blue", label="command (dataset action)"
            )
        ax.plot(series.frame_t, series.state[:, j], "--", lw=1.0, color="black", label="measured (observation.state)")
        unit = "0..1" if layout.unit(j) == "normalized" else "rad"
        ax.set_ylabel(f"{name}\n[{unit}]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        if j % rows == rows - 1 or j == n - 1:
            ax.set_xlabel("time [s]", fontsize=8)
            ax.tick_params(labelbottom=True)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=3, fontsize=8, bbox_to_anchor=(0.5, 0.985))
    fig.suptitle(title, fontsize=10, y=0.995, va="bottom")
    fig.tight_layout(rect=(0, 0, 1, 0.965))
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)


def _threshold_label(report: DatasetReport) -> str:
    return f"flag threshold (robust z {report.rules.z_threshold:g})"


def _values(report: DatasetReport, key: str) -> tuple[np.ndarray, np.ndarray]:
    vals, flagged = [], []
    for q in report.episodes:
        v = q.figures.get(key)
        if q.readable and isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v):
            vals.append(float(v))
            flagged.append(q.index in report.flags)
    return np.array(vals), np.array(flagged, dtype=bool)


def plot_histograms(path: Path, report: DatasetReport) -> list[str]:
    """Histograms of the per-episode figures; flagged episodes stacked in red, flag thresholds dashed."""
    plt = _pyplot()
    keys = [k for k in HISTOGRAMS if _values(report, k)[0].size]
    if not keys:
        return []
    cols = 2
    rows = math.ceil(len(keys) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(11, 3.0 * rows), squeeze=False)
    for k, key in enumerate(keys):
        ax = axes[k // cols][k % cols]
        values, flagged = _values(report, key)
        positive = values[values > 0]
        log = positive.size == values.size and positive.size > 1 and positive.max() / positive.min() > 20
        if log:
            bins = np.geomspace(positive.min() * 0.9, positive.max() * 1.1, 16)
            ax.set_xscale("log")
        else:
            pad = 0.05 * (values.max() - values.min()) or 0.5
            bins = np.linspace(values.min() - pad, values.max() + pad, 16)
        ax.hist(
            [values[~flagged], values[flagged]],
            bins=bins,
            stacked=True,
            color=[OK_COLOR, FLAG_COLOR],
            label=["episodes", "flagged episodes"],
        )
        scale = report.scales.get(key)
        if scale is not None:
            ax.axvline(scale.limit, color="black", ls="--", lw=1, label=_threshold_label(report))
        ax.set_xlabel(HISTOGRAMS[key], fontsize=9)
        ax.set_ylabel("episodes", fontsize=9)
        ax.yaxis.get_major_locator().set_params(integer=True)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for k in range(len(keys), rows * cols):
        axes[k // cols][k % cols].set_visible(False)
    fig.suptitle(f"Per-episode figures of {Path(report.root).name} ({report.num_episodes} episodes)", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return keys


def plot_overview(path: Path, report: DatasetReport) -> None:
    """Jerk RMS of each episode's action (log scale): flagged in red, failed as crosses, threshold dashed."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(max(6.0, 0.3 * report.num_episodes + 2), 3.6))
    groups: dict[tuple[str, bool], tuple[list[int], list[float]]] = {
        ("kept", False): ([], []),
        ("flagged", False): ([], []),
        ("kept", True): ([], []),
        ("flagged", True): ([], []),
    }
    unreadable = []
    for q in report.episodes:
        v = q.figures.get("action_jerk_rms")
        if not q.readable or not v or not np.isfinite(v) or v <= 0:
            unreadable.append(q.index)
            continue
        key = ("flagged" if q.index in report.flags else "kept", q.figures.get("success") is False)
        groups[key][0].append(q.index)
        groups[key][1].append(v)
    style = {
        ("kept", False): ("o", OK_COLOR, "kept"),
        ("flagged", False): ("o", FLAG_COLOR, "flagged"),
        ("kept", True): ("x", OK_COLOR, "kept, task failed"),
        ("flagged", True): ("x", FLAG_COLOR, "flagged, task failed"),
    }
    for key, (xs, ys) in groups.items():
        if xs:
            marker, color, label = style[key]
            ax.plot(xs, ys, marker, color=color, ms=8, mew=2, ls="none", label=label)
    scale = report.scales.get("action_jerk_rms")
    if scale is not None:
        ax.axhline(scale.limit, color="black", ls="--", lw=1, label=_threshold_label(report))
        ax.axhline(scale.median, color="gray", ls=":", lw=1, label="median")
    for i in unreadable:
        ax.axvline(i, color=FLAG_COLOR, lw=6, alpha=0.25)
        ax.annotate(
            "unreadable",
            (i, 0.5),
            xycoords=("data", "axes fraction"),
            rotation=90,
            fontsize=7,
            ha="center",
            va="center",
        )
    if any(groups[k][0] for k in groups):
        ax.set_yscale("log")
    ax.set_xlabel("episode")
    ax.set_ylabel("jerk RMS of the action [rad/s³]")
    ax.set_xticks([q.index for q in report.episodes])
    ax.set_xlim(-0.5, report.num_episodes - 0.5)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title("Roughness per episode (action at the dataset fps, arm joints)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
