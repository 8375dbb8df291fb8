"""``report.md`` of a dataset report: summary, flagged episodes with reasons, a per-episode table, the figures."""

from __future__ import annotations

from typing import Any

from uttg_collect.replay.dataset_report import DatasetReport

#: per-episode table columns: figure key -> (header, format)
COLUMNS: dict[str, tuple[str, str]] = {
    "success": ("success", "{}"),
    "frames": ("frames", "{:d}"),
    "method": ("method", "{}"),
    "action_mav": ("MAV [rad/s²]", "{:.3g}"),
    "action_jerk_rms": ("jerk RMS [rad/s³]", "{:.3g}"),
    "command_jerk_rms": ("cmd jerk RMS [rad/s³]", "{:.3g}"),
    "latency_ms": ("latency [ms]", "{:.0f}"),
    "tracking_error_mrad": ("track err [mrad]", "{:.1f}"),
    "state_error_mrad": ("meas−cmd [mrad]", "{:.1f}"),
    "limit_violations_command": ("limit hits", "{:d}"),
    "ik_pos_err_mm_p95": ("IK p95 [mm]", "{:.2f}"),
    "input_dropped": ("dropped in", "{:d}"),
}
SUMMARY_ROWS: dict[str, str] = {
    "action_mav": "MAV of the action at the dataset fps [rad/s²]",
    "action_jerk_rms": "jerk RMS of the action at the dataset fps [rad/s³]",
    "command_mav": "MAV of the output-rate command [rad/s²]",
    "command_jerk_rms": "jerk RMS of the output-rate command [rad/s³]",
    "latency_ms": "latency operator input → command [ms]",
    "tracking_error_mrad": "tracking error at that latency [mrad]",
    "tracking_error_lag0_mrad": "tracking error without lag compensation [mrad]",
    "state_error_mrad": "mean |measured − commanded| [mrad]",
    "limit_violations_command": "command samples × joints beyond v/a/j/position limits",
    "clipped_commands": "commands the sim clipped into range (grippers: expected)",
    "command_underruns": "servo ticks the planner had not computed in time (sent from the published plan)",
    "guard_acted": "servo ticks on which the output guard held a command to the limits",
    "ik_pos_err_mm_p95": "IK position residual p95 [mm]",
    "ik_rot_err_deg_p95": "IK rotation residual p95 [deg]",
    "input_dropped": "dropped operator inputs (duplicate, out of order, future)",
    "input_invalid": "rejected operator inputs (NaN, bad pose, IK failure)",
    "input_rate_hz": "measured input rate [Hz]",
}
PLOT_TEXT = {
    "worst_episode.png": "**Worst episode, joint by joint.** The episode with the highest jerk RMS of its action. "
    "Orange dots: the operator's input as joint targets (after IK for pose inputs); blue: the "
    "command sent at the output rate; dashed black: the measured joints stored as "
    "`observation.state`. Steps in blue mean an unsmoothed command; a gap between blue and "
    "black means the servo could not follow.",
    "histograms.png": "**Histograms of the per-episode figures.** Red: flagged episodes; dashed line: the "
    "roughness flag threshold (robust z on log MAV / log jerk). A long right tail is where "
    "the bad demonstrations are.",
    "episodes_overview.png": "**Roughness per episode.** Jerk RMS of each episode's action (log scale); red "
    "are flagged, crosses failed the task; dashed: the flag threshold, dotted: the median.",
}


def _fmt(value: Any, fmt: str) -> str:
    if value is None:
        return "–"
    try:
        return fmt.format(value)
    except (ValueError, TypeError):
        return str(value)


def render_markdown(report: DatasetReport, plots: list[str], drop_command: str | None) -> str:
    s = report.summary()
    rate = f"{100 * s['success_rate']:.0f} %" if s["success_rate"] is not None else "unknown"
    lines = [
        f"# Dataset quality report: `{report.root}`",
        "",
        f"{s['episodes']} episodes ({s['readable']} readable, {s['frames']} frames at {report.fps:g} fps), robot "
        f"`{report.robot}`; task success {s['successes']}/{s['readable']} ({rate}); **{s['flagged']} flagged**.",
        "Smoothness, latency and limits are over the arm joints "
        f"({', '.join(report.layout.names[i] for i in report.layout.arm)}); grippers are normalized (0..1).",
        "",
        "## Flagged episodes",
        "",
    ]
    if report.flags:
        lines += ["| episode | reasons |", "|---:|---|"]
        lines += [f"| {i} | {'; '.join(r)} |" for i, r in sorted(report.flags.items())]
        if drop_command:
            lines += ["", f"Drop them with `{drop_command}`."]
    else:
        lines.append("None.")
    lines += ["", "## Summary over episodes", "", "| figure | median | mean | min | max |", "|---|---:|---:|---:|---:|"]
    for key, label in SUMMARY_ROWS.items():
        stat = s["figures"].get(key)
        if stat:
            stats = " | ".join(f"{stat[k]:.4g}" for k in ("median", "mean", "min", "max"))
            lines.append(f"| {label} | {stats} |")
    lines += [
        "",
        "## Episodes",
        "",
        "| episode | " + " | ".join(h for h, _ in COLUMNS.values()) + " |",
        "|---:|" + "---:|" * len(COLUMNS),
    ]
    for q in report.episodes:
        mark = f"**{q.index}** ⚑" if q.index in report.flags else str(q.index)
        if not q.readable:
            lines.append(f"| {mark} | unreadable |" + " |" * (len(COLUMNS) - 1))
            continue
        cells = [_fmt(q.figures.get(k), fmt) for k, (_, fmt) in COLUMNS.items()]
        if q.figures.get("latency_at_cap"):
            cells[list(COLUMNS).index("latency_ms")] = "≥" + cells[list(COLUMNS).index("latency_ms")]
        lines.append(f"| {mark} | " + " | ".join(cells) + " |")
    problems = [(q.index, p) for q in report.episodes for p in q.problems]
    if problems:
        lines += ["", "## Problems", ""] + [f"- {p}" for _, p in problems]
    if report.notes:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in report.notes]
    if plots:
        lines += ["", "## Figures", ""]
        for name in plots:
            lines += [f"![{name}]({name})", "", PLOT_TEXT.get(name, ""), ""]
    lines += [
        "",
        "Latency `≥300` means the lag search hit its 300 ms cap. Flag rule: robust z = "
        f"0.6745 (log x − median) / MAD > {report.rules.z_threshold:g} on MAV or jerk RMS of the action"
        + (", or the task failed." if report.rules.flag_failed else "."),
    ]
    return "\n".join(lines) + "\n"
