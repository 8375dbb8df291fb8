"""Re-run an episode's raw operator input through the recording pipeline (IK -> predictor -> generator -> sim).

The rig is built as ``uttg-record`` built it for that episode (robot, env, output rate, fps, watchdog, IK
posture weight, gripper margin: from the episode record and the session run that recorded it), with the
method and input rate the caller chooses, on the simulated clock. Wall-clock recordings are re-run on the
simulated clock too: each sample arrives at its recorded arrival time, the servo ticks are exact.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from uttg_collect.pipeline.episode import EpisodeResult
from uttg_collect.pipeline.frames import FrameSink
from uttg_collect.replay.recorded_input import RecordedInputSource, recorded_rows, resample_rows
from uttg_collect.replay.records import EpisodeRecord

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class RerunSettings:
    method: str
    rate_in: float | None  # None: the recorded samples as they came
    rate_out: float
    fps: float
    time_limit_s: float
    cameras: tuple[str, ...] = ()
    width: int = 640
    height: int = 480


@dataclass
class RerunResult:
    result: EpisodeResult
    metrics: dict  # command_metrics of the re-generated output
    rate_in: float
    samples: int


def _source_finished(record: EpisodeRecord) -> bool:
    reason = str((record.meta.get("outcome") or {}).get("reason") or "")
    return "source" in reason


def rerun_input(record: EpisodeRecord, session_config: dict, settings: RerunSettings, sink: FrameSink) -> RerunResult:
    """Run ``record``'s input through ``settings.method`` (see module docstring); frames go to ``sink``."""
    import uttg_collect.envs  # noqa: F401  (headless GL backend before MuJoCo is imported)
    from uttg_collect.pipeline.clocks import SimClock
    from uttg_collect.pipeline.episode import EpisodeSpec
    from uttg_collect.pipeline.episode_loop import run_episode
    from uttg_collect.pipeline.episode_metrics import command_metrics
    from uttg_collect.pipeline.rig import Rig, RigConfig
    from uttg_collect.settings import GeneratorSettings
    from uttg_collect.settings.ik import IKSettings

    rows = recorded_rows(record)
    nominal = record.rate("input_hz") or record.rate("input_measured_hz")
    if settings.rate_in:
        rows = resample_rows(rows, settings.rate_in)
        nominal = settings.rate_in
    if not nominal:
        raise ValueError(f"episode {record.index}: the record has no input rate; pass --rate-in HZ")
    seed, poses = record.scene()
    source = RecordedInputSource(rows, nominal, finishes=_source_finished(record), scene_poses=poses or None)
    defaults = RigConfig()
    sim = session_config.get("sim") or {}
    generator = session_config.get("generator") or session_config  # recorded before --generator.*: flat keys
    ik = session_config.get("ik") or {
        "posture_weight": session_config.get("ik_posture_weight", defaults.ik.posture_weight)
    }
    config = RigConfig(
        robot=record.robot or defaults.robot,
        env=record.env,
        generator=GeneratorSettings(
            method=settings.method,
            rate_out=settings.rate_out,
            watchdog_s=float(generator.get("watchdog_s", defaults.generator.watchdog_s)),
        ),
        fps=settings.fps,
        cameras=settings.cameras,
        width=settings.width,
        height=settings.height,
        geom_groups=tuple(sim["geom_groups"]) if sim.get("geom_groups") else None,
        ik=IKSettings(posture_weight=ik.get("posture_weight", defaults.ik.posture_weight)),
        gripper_margin=float(record.meta.get("gripper_margin", defaults.gripper_margin)),
    )
    rig = Rig(config, source)
    try:
        clock = SimClock()
        rig.open_source(clock.now)
        spec = EpisodeSpec(
            index=record.index,
            seed=seed if seed is not None else record.index,
            time_limit_s=settings.time_limit_s,
            scene_poses=poses or None,
        )
        result = run_episode(rig, spec, sink, clock=clock)
        metrics = command_metrics(result.log, rig.limits, settings.rate_out, rig.robot.arm_indices)
    finally:
        rig.close()
    logger.info(
        "re-ran episode %d: %d input samples at %g Hz through %s -> %d frames, %s",
        record.index,
        len(rows),
        nominal,
        settings.method,
        result.frames,
        "success" if result.success else "no success",
    )
    return RerunResult(result=result, metrics=metrics, rate_in=float(nominal), samples=len(rows))
