"""``uttg-evaluate dataset``: quality figures of every episode, outlier flags, and a dataset summary.

Each episode is read on its own (:mod:`.dataset`); a corrupt data file, video or record is reported with the
file and the episode, the episode is flagged, and the evaluation goes on with the others.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uttg_collect.replay.dataset import RecordedDataset
from uttg_collect.replay.episode_quality import EpisodeQuality, episode_quality
from uttg_collect.replay.errors import EpisodeReadError, MissingFieldError
from uttg_collect.replay.layout import ActionLayout, action_layout
from uttg_collect.replay.outliers import FlagRules, RobustScale, flag_episodes
from uttg_collect.replay.records import EpisodeRecord, load_record

logger = logging.getLogger(__name__)

#: figures summarized over episodes (mean, median, min, max)
SUMMARY_KEYS = (
    "action_mav",
    "action_jerk_rms",
    "command_mav",
    "command_jerk_rms",
    "latency_ms",
    "tracking_error_mrad",
    "tracking_error_lag0_mrad",
    "max_error_mrad",
    "state_error_mrad",
    "limit_violations_command",
    "limit_violations_action",
    "clipped_commands",
    "ik_pos_err_mm_p95",
    "ik_rot_err_deg_p95",
    "input_dropped",
    "input_invalid",
    "input_rate_hz",
    "duration_s",
    "command_underruns",
    "guard_acted",
)


@dataclass
class DatasetReport:
    root: str
    fps: float
    robot: str | None
    num_episodes: int
    layout: ActionLayout
    episodes: list[EpisodeQuality]
    flags: dict[int, list[str]]
    scales: dict[str, RobustScale]
    rules: FlagRules
    notes: list[str] = field(default_factory=list)

    @property
    def flagged(self) -> list[int]:
        return sorted(self.flags)

    def summary(self) -> dict[str, Any]:
        readable = [q for q in self.episodes if q.readable]
        known = [q.figures["success"] for q in readable if q.figures.get("success") is not None]
        out: dict[str, Any] = {
            "episodes": self.num_episodes,
            "readable": len(readable),
            "flagged": len(self.flags),
            "successes": int(sum(known)),
            "success_rate": float(np.mean(known)) if known else None,
            "frames": int(sum(q.figures.get("frames", 0) for q in readable)),
        }
        stats = {}
        for key in SUMMARY_KEYS:
            values = np.array(
                [
                    q.figures[key]
                    for q in readable
                    if isinstance(q.figures.get(key), (int, float)) and not isinstance(q.figures.get(key), bool)
                ],
                dtype=float,
            )
            values = values[np.isfinite(values)]
            if values.size:
                stats[key] = {
                    "mean": float(values.mean()),
                    "median": float(np.median(values)),
                    "min": float(values.min()),
                    "max": float(values.max()),
                    "episodes": int(values.size),
                }
        out["figures"] = stats
        return out

    def worst_episode(self) -> int | None:
        """The readable episode with the highest jerk RMS of its action (the roughest demonstration)."""
        scored = [(q.figures.get("action_jerk_rms") or -1.0, q.index) for q in self.episodes if q.readable]
        return max(scored)[1] if scored else None

    def to_dict(self) -> dict[str, Any]:
        return {
            "schema": "uttg_collect.dataset_report/1",
            "dataset": {
                "root": self.root,
                "fps": self.fps,
                "robot": self.robot,
                "episodes": self.num_episodes,
                "action_names": list(self.layout.names),
                "arm_joints": [self.layout.names[i] for i in self.layout.arm],
            },
            "summary": self.summary(),
            "flag_rules": {
                "z_threshold": self.rules.z_threshold,
                "flag_failed": self.rules.flag_failed,
                "scales": {
                    k: {"median": s.median, "mad_log": s.mad, "flag_above": s.limit} for k, s in self.scales.items()
                },
            },
            "flagged": {str(i): reasons for i, reasons in sorted(self.flags.items())},
            "worst_episode": self.worst_episode(),
            "episodes": [
                {
                    "episode": q.index,
                    "readable": q.readable,
                    "flagged": q.index in self.flags,
                    "problems": q.problems,
                    **q.figures,
                }
                for q in self.episodes
            ],
            "notes": self.notes,
        }


def _read_record(dataset: RecordedDataset, index: int, notes: set[str]) -> tuple[EpisodeRecord | None, list[str]]:
    try:
        return load_record(dataset.root, index), []
    except MissingFieldError as err:
        notes.add(
            "Some episodes have no UTTG record (meta/uttg/episodes/): success, latency, IK residuals and "
            "input counts are unknown for them; only the LeRobot columns were evaluated."
        )
        logger.warning("%s", err)
        return None, []
    except EpisodeReadError as err:
        logger.error("%s", err)
        return None, [str(err)]


def _check_videos(dataset: RecordedDataset, index: int, expected: int) -> tuple[dict[str, int], list[str]]:
    from uttg_collect.replay.video_check import count_segment_frames

    counts, problems = {}, []
    for key in dataset.video_keys:
        try:
            segment = dataset.video_segment(index, key)
            counts[key] = count_segment_frames(dataset.root, segment, dataset.fps, index)
            if counts[key] != expected:
                problems.append(
                    f"episode {index}: {segment.path}: {counts[key]} frames of {key} decoded, expected {expected}"
                )
        except EpisodeReadError as err:
            problems.append(str(err))
        except KeyError as err:
            problems.append(f"episode {index}: meta/episodes has no location for video {key} ({err})")
    for problem in problems:
        logger.error("%s", problem)
    return counts, problems


def episode_qualities(
    dataset: RecordedDataset, indices: Sequence[int], check_videos: bool, notes: set[str], progress: bool = False
) -> list[EpisodeQuality]:
    """The figures of episodes ``indices`` (an unreadable one is reported and marked, the others go on)."""
    from tqdm import tqdm

    layout = action_layout(dataset.robot_type, dataset.action_names)
    episodes: list[EpisodeQuality] = []
    for index in tqdm(indices, desc="episodes", unit="episode", disable=not progress):
        record, problems = _read_record(dataset, index, notes)
        limits = record.limits() if record is not None else None
        try:
            frames = dataset.read_frames(index)
        except EpisodeReadError as err:
            logger.error("%s", err)
            quality = EpisodeQuality(index, readable=False, problems=problems + [str(err)])
            if record is not None:
                outcome = record.meta.get("outcome") or {}
                quality.figures.update(
                    success=outcome.get("success"), max_reward=outcome.get("max_reward"), method=record.method
                )
            episodes.append(quality)
            continue
        quality = episode_quality(frames, record, layout, limits, dataset.fps)
        quality.problems = problems + quality.problems
        if check_videos and dataset.video_keys:
            counts, video_problems = _check_videos(dataset, index, len(frames.action))
            quality.figures["video_frames"] = counts
            quality.problems.extend(video_problems)
        episodes.append(quality)
    return episodes


def build_report(
    dataset: RecordedDataset,
    episodes: list[EpisodeQuality],
    rules: FlagRules,
    check_videos: bool,
    notes: set[str],
) -> DatasetReport:
    """Flags over all episodes (robust scales need them all) and the report."""
    if not check_videos:
        notes.add("Videos were not decoded (--skip-video-check).")
    flags, scales = flag_episodes(episodes, rules)
    if len([q for q in episodes if q.readable]) < 3:
        notes.add("Fewer than 3 readable episodes: no roughness outliers can be flagged.")
    return DatasetReport(
        root=str(dataset.root),
        fps=dataset.fps,
        robot=dataset.robot_type,
        num_episodes=dataset.num_episodes,
        layout=action_layout(dataset.robot_type, dataset.action_names),
        episodes=episodes,
        flags=flags,
        scales=scales,
        rules=rules,
        notes=sorted(notes),
    )


def evaluate_dataset(
    dataset: RecordedDataset | str | Path,
    rules: FlagRules | None = None,
    check_videos: bool = True,
    progress: bool = False,
) -> DatasetReport:
    """Figures and flags of every episode (a path raises :class:`NotADatasetError` for a non-dataset)."""
    rules = rules or FlagRules()
    if not isinstance(dataset, RecordedDataset):
        dataset = RecordedDataset(dataset)
    notes: set[str] = set()
    episodes = episode_qualities(dataset, range(dataset.num_episodes), check_videos, notes, progress)
    return build_report(dataset, episodes, rules, check_videos, notes)
