"""Re-execute one recorded episode in its simulation from its initial scene, and compare with the recording.

Sources of the commands (``--source``):

- ``action``: the dataset's ``action`` column (dataset fps), linearly interpolated to the output rate (or held,
  ``interpolate=False``, like ``lerobot-replay``) - what a policy trained on the dataset is taught to send
- ``command``: the stored output-rate command stream (``command_q``) - a determinism check: the replay should
  match the recording to float32 rounding
- ``input``: the raw operator input re-run through the pipeline with any method and input rate
  (:mod:`.rerun`) - what the demonstration would have looked like with another trajectory generator

The deviation is the measured joint state of the replay against the recorded ``observation.state`` (and the
replayed command against the recorded ``action``), per joint, RMS and max over the common frames.
"""

from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uttg_collect.provenance import generator_changed
from uttg_collect.replay.dataset import RecordedDataset
from uttg_collect.replay.deviation import trajectory_deviation
from uttg_collect.replay.frame_collector import FrameCollector
from uttg_collect.replay.layout import action_layout
from uttg_collect.replay.records import EpisodeRecord, load_record

logger = logging.getLogger(__name__)

SOURCES = ("action", "command", "input")
#: env name -> camera used for the replay video when the recording had none


@dataclass
class ReplayOptions:
    source: str = "action"
    method: str | None = None  # input: default the recorded method
    rate_in: float | None = None  # input: default the recorded samples as they came
    rate_out: float | None = None  # default the recorded output rate
    interpolate: bool = True  # action: linear between frames (True) or hold (False)
    video: Path | None = None
    camera: str | None = None
    video_size: tuple[int, int] | None = None  # (width, height)


@dataclass
class ReplayReport:
    root: str
    episode: int
    source: str
    env: str
    rate_out: float
    fps: float
    recorded: dict[str, Any]
    replayed: dict[str, Any]
    state_deviation: dict[str, Any]
    action_deviation: dict[str, Any]
    method: str | None = None
    rate_in: float | None = None
    interpolation: str | None = None
    command_metrics: dict[str, Any] = field(default_factory=dict)
    recorded_metrics: dict[str, Any] = field(default_factory=dict)
    video: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _time_limit(record: EpisodeRecord, session_config: dict, frames: int, fps: float) -> float:
    """The recorded episode's cap: its own length unless it ended early because the source did."""
    reason = str((record.meta.get("outcome") or {}).get("reason") or "")
    if not reason.startswith("source"):
        return frames / fps
    configured = (session_config.get("dataset") or {}).get("episode_time_s")
    if configured:
        return float(configured)
    from uttg_collect.kinematics.errors import RobotConfigError
    from uttg_collect.kinematics.robot_defaults import load_robot_defaults

    try:
        return load_robot_defaults(record.robot).episode_time_s if record.robot else frames / fps + 5.0
    except RobotConfigError:  # a robot file that is not here any more: the recording plus a margin
        return frames / fps + 5.0


def _robot_camera(robot: str | None) -> str:
    """The first camera of the robot file's ``defaults:`` (for records that name no camera)."""
    from uttg_collect.kinematics.errors import RobotConfigError
    from uttg_collect.kinematics.robot_defaults import load_robot_defaults

    try:
        cameras = load_robot_defaults(robot).cameras if robot else ()
    except RobotConfigError:
        cameras = ()
    return cameras[0] if cameras else "top"


def _video_settings(record: EpisodeRecord, env: str, options: ReplayOptions) -> tuple[str, int, int]:
    cameras = record.meta.get("cameras") or []
    camera = options.camera or (cameras[0] if cameras else _robot_camera(record.robot))
    if options.video_size:
        width, height = options.video_size
    else:
        size = record.meta.get("image_size") or [480, 640]
        height, width = int(size[0]), int(size[1])
    return camera, width - width % 2, height - height % 2


def replay_episode(dataset: RecordedDataset, index: int, options: ReplayOptions) -> ReplayReport:
    """Replay episode ``index`` of ``dataset`` (see module docstring)."""
    from uttg_collect.envs.rendering import RenderConfig
    from uttg_collect.envs.video import Mp4Writer

    if options.source not in SOURCES:
        raise ValueError(f"--source must be one of {', '.join(SOURCES)}, got {options.source!r}")
    dataset.check_episode(index)
    record = load_record(dataset.root, index)
    seed, poses = record.scene()
    if not record.env:
        from uttg_collect.replay.errors import MissingFieldError

        raise MissingFieldError(f"episode {index}: its record names no sim env ('env')")
    if options.source == "input":
        record.require_input()
    elif options.source == "command":
        record.require_commands()
    frames = dataset.read_frames(index)
    fps = dataset.fps
    rate_out = float(options.rate_out or record.rate("output_hz") or fps)
    session_config = dataset.session_run(index).get("config") or {}
    layout = action_layout(record.robot or dataset.robot_type, dataset.action_names)
    camera, width, height = _video_settings(record, record.env, options)
    writer = Mp4Writer(options.video, fps) if options.video else None
    sink = FrameCollector(writer, camera)
    report_extra: dict[str, Any] = {}
    try:
        if options.source == "input":
            from uttg_collect.replay.rerun import RerunSettings, rerun_input

            method = options.method or record.method
            changed = generator_changed(record.meta.get("software"))
            if changed and not options.method:
                logger.warning(
                    "episode %d: re-running its input with %s, but the generator may have changed: %s",
                    index,
                    method,
                    changed,
                )
            if not method:
                raise ValueError(f"episode {index}: the record names no method; pass --method")
            settings = RerunSettings(
                method=method,
                rate_in=options.rate_in,
                rate_out=rate_out,
                fps=fps,
                time_limit_s=_time_limit(record, session_config, len(frames.timestamp), fps),
                cameras=(camera,) if writer else (),
                width=width,
                height=height,
            )
            rerun = rerun_input(record, session_config, settings, sink)
            replayed = {
                "success": bool(rerun.result.success),
                "max_reward": float(rerun.result.max_reward),
                "frames": sink.frames,
                "reason": rerun.result.reason,
                "input_samples": rerun.samples,
            }
            report_extra = {
                "method": method,
                "rate_in": rerun.rate_in,
                "command_metrics": rerun.metrics,
                "recorded_metrics": record.meta.get("metrics") or {},
            }
        else:
            from uttg_collect.envs import make_env
            from uttg_collect.replay.playback import action_commands, play_commands

            if options.source == "command":
                commands = np.asarray(record.arrays["command_q"], dtype=float)
                if options.rate_out and not math.isclose(rate_out, record.rate("output_hz") or rate_out):
                    raise ValueError("--rate-out cannot change the rate of --source command (the stored stream's)")
            else:
                n_ticks = (
                    len(record.arrays["command_t"])
                    if record.has_commands
                    else int(math.ceil(len(frames.action) * rate_out / fps - 1e-9))
                )
                commands = action_commands(frames.action, fps, rate_out, n_ticks, options.interpolate)
                report_extra = {"interpolation": "linear" if options.interpolate else "hold"}
            env = make_env(record.env)
            try:
                env.reset(seed=seed, render=False, **poses)
                outcome = play_commands(
                    env,
                    commands,
                    rate_out,
                    fps,
                    len(frames.action),
                    sink,
                    (camera,) if writer else (),
                    RenderConfig(width=width, height=height),
                )
            finally:
                env.close()
            replayed = {
                "success": outcome.success,
                "max_reward": outcome.max_reward,
                "frames": sink.frames,
                "reason": outcome.reason or "end of recording",
            }
    finally:
        if writer is not None:
            writer.close()
    outcome_rec = record.meta.get("outcome") or {}
    return ReplayReport(
        root=str(dataset.root),
        episode=index,
        source=options.source,
        env=record.env,
        rate_out=rate_out,
        fps=fps,
        recorded={
            "success": outcome_rec.get("success"),
            "max_reward": outcome_rec.get("max_reward"),
            "frames": len(frames.timestamp),
            "reason": outcome_rec.get("reason"),
            "method": record.method,
        },
        replayed=replayed,
        state_deviation=trajectory_deviation(sink.states(), frames.state, layout.names, layout.arm),
        action_deviation=trajectory_deviation(sink.actions(), frames.action, layout.names, layout.arm),
        video=str(options.video) if options.video else None,
        **report_extra,
    )
