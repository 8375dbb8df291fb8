"""Plots of a stream benchmark: reference, input and each method's output for one joint."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_stream(
    path: str | Path,
    ref_t: np.ndarray,
    ref_q: np.ndarray,
    input_t: np.ndarray,
    input_q: np.ndarray,
    outputs: dict[str, tuple[np.ndarray, np.ndarray]],
    joint: int,
    joint_name: str,
    window: tuple[float, float] | None = None,
) -> None:
    """Position and acceleration of ``joint`` over ``window`` (seconds), one line per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lo, hi = window or (ref_t[0], ref_t[-1])
    fig, (ax_q, ax_a) = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    for name, (t, q) in outputs.items():
        m = (t >= lo) & (t <= hi)
        ax_q.plot(t[m], q[m, joint], label=name, lw=1.2)
        dt = t[1] - t[0]
        acc = np.diff(q[:, joint], n=2) / dt**2
        ax_a.plot(t[1:-1][m[1:-1]], acc[m[1:-1]], label=name, lw=0.9)
    m = (ref_t >= lo) & (ref_t <= hi)
    ax_q.plot(ref_t[m], ref_q[m, joint], "k.", ms=3, label="reference (native rate)")
    m = (input_t >= lo) & (input_t <= hi)
    ax_q.plot(input_t[m], input_q[m, joint], "rx", ms=5, label="input (re-sampled)")
    ax_q.set_ylabel(f"{joint_name} position [rad]")
    ax_a.set_ylabel("acceleration [rad/s²]")
    ax_a.set_xlabel("time [s]")
    ax_q.legend(loc="best", fontsize=8)
    ax_q.grid(alpha=0.3)
    ax_a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_pareto(
    path: str | Path,
    title: str,
    points: dict[str, tuple[float, float]],
    curves: dict[str, list[tuple[float, float]]],
    marked: tuple[str, ...] = ("uttg-smooth", "uttg-fast"),
) -> None:
    """MAV (log) against latency: one dot per method, a line per curve (a sweep or a frontier), presets starred.

    ``points``: method → (latency ms, MAV); ``curves``: label → [(latency ms, MAV), ...] in drawing order.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    for k, (label, pts) in enumerate(curves.items()):
        if not pts:
            continue
        x, y = zip(*pts)
        if "frontier" in label:
            ax.plot(x, y, "--", color="k", lw=1.4, label=label)
        else:
            ax.plot(x, y, "-o", color=f"C{k % 10}", lw=1.2, ms=4, label=label)
    singles = [(name, p) for name, p in points.items() if not name.startswith("oneeuro")]  # One Euro: curves
    for k, (name, (lat, mav)) in enumerate(singles):
        star = name in marked
        ax.plot(
            [lat],
            [mav],
            "*" if star else "s",
            ms=14 if star else 7,
            label=name,
            zorder=5,
            color=f"C{(k + len(curves)) % 10}",
        )
        ax.annotate(name, (lat, mav), textcoords="offset points", xytext=(6, 4 if k % 2 else -11), fontsize=8)
    ax.set_yscale("log")
    ax.set_xlabel("latency [ms]")
    ax.set_ylabel("MAV [rad/s²] (log)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="best", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
