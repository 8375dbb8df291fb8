"""One episode on the simulated clock: deterministic, single-threaded, as fast as the machine allows.

Per output tick ``t_k = k / f_out``: poll the source for samples that arrived by ``t_k`` -> input stage (IK)
-> ``follower.push``; ``q_k = follower.state(t_k)`` -> output guard (:mod:`command_output`) -> ``env.set_command``; take every dataset frame that
falls in ``[t_k, t_k+1)`` (advance the physics to its instant, measure, render, hand to the sink); advance
the physics to ``t_k+1``; ask the episode controller whether to go on. Frames are rendered and written on
a thread of their own (:mod:`frame_pipe`), which changes nothing in the result, only the speed.
"""

from __future__ import annotations

import contextlib
import logging
import time

from uttg_collect.pipeline.clocks import SimClock
from uttg_collect.pipeline.command_output import CommandOutput
from uttg_collect.pipeline.episode import EpisodeResult, EpisodeSpec, ProgressFn, follower_summary
from uttg_collect.pipeline.episode_end import EpisodeController, EpisodeEvents
from uttg_collect.pipeline.episode_log import EpisodeLog
from uttg_collect.pipeline.feed import push_target
from uttg_collect.pipeline.frame_pipe import FramePipe, FrameSnapshot
from uttg_collect.pipeline.frames import FrameSchedule, FrameSink
from uttg_collect.pipeline.rig import Rig
from uttg_collect.pipeline.scene_view import EnvSceneView
from uttg_collect.pipeline.watchdog import InputWatchdog
from uttg_collect.sources.base import EpisodeContext

logger = logging.getLogger(__name__)

#: frames the render/record thread may lag behind the simulated clock before the loop waits for it
SIM_QUEUE_FRAMES = 25


def reset_scene(rig: Rig, spec: EpisodeSpec) -> object:
    """Reset the env for ``spec``; returns the first observation."""
    poses = spec.scene_poses or {}
    return rig.env.reset(seed=spec.seed, render=False, **poses)


def new_log(rig: Rig) -> EpisodeLog:
    return EpisodeLog(kind=rig.source.kind, action_dim=rig.robot.action_dim,
                      num_end_effectors=len(rig.robot.end_effectors), num_grippers=len(rig.robot.gripper_indices))


def run_episode_sim(
    rig: Rig,
    spec: EpisodeSpec,
    sink: FrameSink | None = None,
    events: EpisodeEvents | None = None,
    progress: ProgressFn | None = None,
    clock: SimClock | None = None,
) -> EpisodeResult:
    """Run one episode (see module docstring) and return its result; frames go to ``sink``."""
    env, source, stage = rig.env, rig.source, rig.input_stage
    clock = clock or SimClock()
    clock.set(0.0)
    obs = reset_scene(rig, spec)
    scene = env.scene_state()
    follower = rig.new_follower()
    follower.reset(0.0, obs.qpos)
    log = new_log(rig)
    stage.reset(obs.qpos, log)
    source.start_episode(EpisodeContext(spec.index, spec.seed, EnvSceneView(env, rig.fk_action), scene))
    dt = 1.0 / rig.config.output_rate
    output = CommandOutput(rig.planning_limits, rig.limits, dt)
    output.reset(obs.qpos)
    controller = EpisodeController(spec.time_limit_s, dt, events, tail_s=rig.config.tail_s)
    watchdog = InputWatchdog(rig.config.watchdog_s)
    frames = FrameSchedule(rig.config.fps)
    on_frame = None if progress is None else (lambda n, t: progress(n, t, env.success))
    pipe = FramePipe(env.model, rig.cameras, rig.render_config, sink, on_frame, maxsize=SIM_QUEUE_FRAMES)
    started = time.perf_counter()
    k = 0
    try:
        while True:
            t = k * dt
            clock.set(t)
            if controller.feeding:
                for sample in source.poll(t):
                    row, stamp, target = stage.process(sample)
                    if target is not None:
                        push_target(follower, log, watchdog, t, row, stamp, target)
                watchdog.stalled(t)
            q = output.send(*follower.state(t))
            env.set_command(q)
            applied = env.command  # clipped into the robot's range: what the dataset stores as the action
            log.add_command(t, q)
            t_next = (k + 1) * dt
            for n, tf in frames.due(t_next):
                env.advance_to(tf)
                measured = env.observe(render=False).qpos
                pipe.put(FrameSnapshot(n, tf, env.data.qpos.copy(), measured, applied))
                log.frame_t.append(tf)
            status = env.advance_to(t_next)
            outcome = controller.step(t_next, q, source.finished(), source.failure(),
                                      status.reason if status.done else None)
            if outcome is not None:
                break
            k += 1
    except BaseException:
        with contextlib.suppress(BaseException):
            pipe.close()
        raise
    finally:
        source.stop_episode()
    pipe.close()
    n_frames = pipe.frames
    status = env.status()
    return EpisodeResult(
        index=spec.index, seed=spec.seed, clock="sim", reason=outcome.reason, discard=outcome.discard,
        stop_session=outcome.stop_session, frames=n_frames, sim_s=env.time, wall_s=time.perf_counter() - started,
        success=status.success, max_reward=status.max_reward, scene=scene, log=log,
        follower_stats=follower_summary(follower), source_stats=dict(source.stats),
        counters={"input_rejected": stage.rejected, "watchdog_stalls": watchdog.stalls,
                  "clipped_commands": status.clipped_commands, "guard_acted": output.guard_acted},
    )
