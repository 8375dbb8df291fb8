"""Write a dataset report to a directory: ``report.json``, ``report.md`` and the PNG figures."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from uttg_collect.replay.dataset import RecordedDataset
from uttg_collect.replay.dataset_plots import EpisodeSeries, plot_episode_joints, plot_histograms, plot_overview
from uttg_collect.replay.dataset_report import DatasetReport
from uttg_collect.replay.episode_quality import accepted_targets
from uttg_collect.replay.errors import ReplayError
from uttg_collect.replay.jsonable import dumps
from uttg_collect.replay.records import load_record
from uttg_collect.replay.report_markdown import render_markdown

logger = logging.getLogger(__name__)


def episode_series(dataset: RecordedDataset, index: int) -> EpisodeSeries:
    """Frames, command stream and accepted input targets of episode ``index`` for plotting."""
    frames = dataset.read_frames(index)
    frame_t = np.arange(len(frames.action)) / dataset.fps
    try:
        record = load_record(dataset.root, index)
    except ReplayError:
        return EpisodeSeries(index, frame_t, frames.state, frames.action)
    command_t = command_q = None
    if record.has_commands:
        command_t = np.asarray(record.arrays["command_t"], float)
        command_q = np.asarray(record.arrays["command_q"], float)
    input_t, input_q = accepted_targets(record)
    label = "operator input (joint target after IK)" if record.input_kind == "poses" else "operator input"
    return EpisodeSeries(
        index,
        frame_t,
        frames.state,
        frames.action,
        command_t,
        command_q,
        input_t if len(input_t) else None,
        input_q if len(input_t) else None,
        label,
    )


def write_report(
    report: DatasetReport, dataset: RecordedDataset, out_dir: str | Path, drop_command: str | None = None
) -> list[Path]:
    """Write the report files into ``out_dir`` (created); returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plots: list[str] = []
    worst = report.worst_episode()
    if worst is not None:
        q = next(e for e in report.episodes if e.index == worst)
        jerk = q.figures.get("action_jerk_rms")
        title = (
            f"Episode {worst} (roughest: action jerk RMS {jerk:.3g} rad/s³"
            f"{', flagged' if worst in report.flags else ''}): input vs command vs measured"
        )
        try:
            plot_episode_joints(out / "worst_episode.png", episode_series(dataset, worst), report.layout, title)
            plots.append("worst_episode.png")
        except ReplayError as err:
            logger.error("cannot plot episode %d: %s", worst, err)
    if plot_histograms(out / "histograms.png", report):
        plots.append("histograms.png")
    plot_overview(out / "episodes_overview.png", report)
    plots.append("episodes_overview.png")
    data = report.to_dict()
    data["plots"] = plots
    (out / "report.json").write_text(dumps(data), encoding="utf-8")
    (out / "report.md").write_text(render_markdown(report, plots, drop_command), encoding="utf-8")
    return [out / "report.json", out / "report.md", *(out / p for p in plots)]
