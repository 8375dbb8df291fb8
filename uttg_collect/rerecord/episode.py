"""One source episode -> one new episode: the recording path of ``uttg-record`` on the simulated clock.

A fresh :class:`~uttg_collect.pipeline.rig.Rig` per episode (env, robot, IK, generator), fed by a
:class:`~uttg_collect.replay.recorded_input.RecordedInputSource`, run by ``run_episode`` into the shard's
:class:`~uttg_collect.dataset.writer.DatasetRecorder`, saved with ``episode_meta`` like any recorded episode:
nothing carries over from the episode before, so an episode is the same whichever task records it (and a
second of set-up per episode buys that). The record gains a ``rerecord`` key: the source episode and seed.
Every episode is kept; one that failed the task or accepted no input is flagged, not dropped.
"""

from __future__ import annotations

import logging
import time
from dataclasses import asdict, dataclass, field
from typing import Any

from uttg_collect.dataset.writer import DatasetRecorder
from uttg_collect.rerecord.inputs import InputEpisode
from uttg_collect.rerecord.plan import RerecordPlan

logger = logging.getLogger(__name__)


@dataclass
class EpisodeRow:
    """What became of one source episode (one line of the run's summary)."""

    source_index: int
    label: str = ""
    #: the episode's index in its shard (None: not saved)
    shard_index: int | None = None
    success: bool | None = None
    frames: int = 0
    reason: str = ""
    flags: list[str] = field(default_factory=list)
    #: the episode could not be read or re-recorded (then ``error`` says why)
    failed: bool = False
    error: str | None = None
    wall_s: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def rig_config(plan: RerecordPlan):
    from uttg_collect.pipeline.rig import RigConfig

    return RigConfig(
        robot=plan.robot,
        env=plan.env,
        generator=plan.generator,
        ik=plan.ik,
        fps=plan.fps,
        cameras=plan.recorded_cameras,
        width=plan.width,
        height=plan.height,
        geom_groups=plan.geom_groups,
    )


def rerecord_episode(plan: RerecordPlan, episode: InputEpisode, recorder: DatasetRecorder, rank: int) -> EpisodeRow:
    """Record ``episode`` into ``recorder`` (see module docstring); raises on a failure of the pipeline."""
    from uttg_collect.pipeline.clocks import SimClock
    from uttg_collect.pipeline.episode import EpisodeSpec
    from uttg_collect.pipeline.episode_loop import run_episode
    from uttg_collect.pipeline.episode_meta import episode_meta
    from uttg_collect.pipeline.rig import Rig
    from uttg_collect.pipeline.session import accepted_inputs
    from uttg_collect.replay.recorded_input import RecordedInputSource

    started = time.perf_counter()
    source = RecordedInputSource(episode.rows, episode.rate_hz, finishes=episode.finishes, scene_poses=episode.scene)
    rig = Rig(rig_config(plan), source)
    try:
        clock = SimClock()
        rig.open_source(clock.now)
        seed = plan.seed_of(episode.index)
        spec = EpisodeSpec(episode.index, seed, plan.episode_time_s, episode.scene)
        result = run_episode(rig, spec, recorder, clock=clock)
        row = EpisodeRow(episode.index, episode.label, success=bool(result.success), frames=int(result.frames))
        row.reason = result.reason
        if result.discard or result.frames == 0:
            recorder.discard_episode()
            row.failed, row.error = True, f"nothing to save ({result.reason})"
            row.wall_s = time.perf_counter() - started
            return row
        if not result.success:
            row.flags.append(f"failed the task (reward {result.max_reward:g}, {result.reason})")
        if accepted_inputs(result) == 0:
            row.flags.append("no input sample was accepted")
        labels = {
            **plan.generator.labels(),
            "source": {"config": {"type": "rerecord", **plan.input.describe()}},
        }
        meta = episode_meta(rig, result, plan.task, labels)
        meta["rerecord"] = {
            "source_episode": episode.index,
            "source": episode.origin,
            "seed": seed,
            "input_rate_hz": episode.rate_hz,
            "input_kind": episode.rows.kind,
            "flags": list(row.flags),
            "shard": rank,  # which task recorded it (not part of the content: differs with the sharding)
        }
        row.shard_index = recorder.save_episode(meta, result.log.arrays())
    finally:
        rig.close()
    row.wall_s = time.perf_counter() - started
    return row
