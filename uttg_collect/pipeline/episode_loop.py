"""One recorded episode in a simulation, on either clock: what ``uttg-record`` does at every output tick.

The driver (:mod:`sim_driver` or :mod:`wall_driver`) produces the command of each tick ``t_k``; here it is
sent to the sim, every dataset frame that falls in ``[t_k, t_k+1)`` is taken at its own instant (the physics
advanced to it, the measured joints, the command in force, a snapshot of ``qpos`` to render), the physics
runs to ``t_k+1``, and the episode controller decides whether to go on. Frames are rendered and written off
the control thread: by a frame thread (:mod:`frame_pipe`; on the simulated clock a bounded queue keeps the
result deterministic) or, on the wall clock with a :mod:`recorder_process` as the sink, in that process.
"""

from __future__ import annotations

import contextlib
import time
from typing import Any

import numpy as np

from uttg_collect.pipeline.clocks import SimClock, WallClock, responsive_threads
from uttg_collect.pipeline.episode import EpisodeResult, EpisodeSpec, ProgressFn
from uttg_collect.pipeline.episode_end import EpisodeController, EpisodeEvents, EpisodeOutcome
from uttg_collect.pipeline.episode_log import EpisodeLog
from uttg_collect.pipeline.frame_pipe import FramePipe, FrameSnapshot
from uttg_collect.pipeline.frames import FrameSchedule, FrameSink
from uttg_collect.pipeline.recorder_process import RecorderProcess
from uttg_collect.pipeline.rig import Rig
from uttg_collect.pipeline.scene_view import EnvSceneView, SnapshotSceneView
from uttg_collect.pipeline.wall_driver import OnTick, WallClockDriver
from uttg_collect.sources.base import EpisodeContext

#: frames the render/record thread may lag behind the simulated clock before the loop waits for it
SIM_QUEUE_FRAMES = 25


class _ProcessPipe:
    """Frames through a :class:`~uttg_collect.pipeline.recorder_process.RecorderProcess` (render + write there)."""

    def __init__(self, recorder: RecorderProcess, on_frame: Any) -> None:
        self.recorder, self.on_frame, self.frames = recorder, on_frame, 0

    @property
    def error(self) -> BaseException | None:
        return self.recorder.error

    def put(self, snapshot: FrameSnapshot) -> None:
        self.recorder.put(snapshot)
        self.frames = snapshot.index + 1
        if self.on_frame is not None:
            self.on_frame(snapshot.index, snapshot.t)

    def close(self) -> None:
        self.frames = self.recorder.flush()
        if self.recorder.error is not None:
            raise self.recorder.error


def _frame_pipe(
    rig: Rig, sink: FrameSink | RecorderProcess | None, on_frame: Any, wall: bool
) -> FramePipe | _ProcessPipe:
    if isinstance(sink, RecorderProcess):
        return _ProcessPipe(sink, on_frame)
    # the wall clock never waits for the frame thread: its queue is unbounded
    return FramePipe(
        rig.env.model, rig.cameras, rig.render_config, sink, on_frame, maxsize=0 if wall else SIM_QUEUE_FRAMES
    )


def new_log(rig: Rig) -> EpisodeLog:
    return EpisodeLog(
        kind=rig.source.kind,
        action_dim=rig.robot.action_dim,
        num_end_effectors=len(rig.robot.end_effectors),
        num_grippers=len(rig.robot.gripper_indices),
    )


def run_episode(
    rig: Rig,
    spec: EpisodeSpec,
    sink: FrameSink | RecorderProcess | None = None,
    events: EpisodeEvents | None = None,
    progress: ProgressFn | None = None,
    clock: SimClock | WallClock | None = None,
) -> EpisodeResult:
    """Run one episode on ``clock`` (default: simulated; see module docstring); frames go to ``sink``."""
    driver = rig.driver(clock or SimClock())
    env, source, pipeline = rig.env, rig.source, driver.pipeline
    wall = isinstance(driver, WallClockDriver)
    obs = env.reset(seed=spec.seed, render=False, **(spec.scene_poses or {}))
    scene = env.scene_state()
    log = new_log(rig)
    dt = driver.dt
    controller = EpisodeController(spec.time_limit_s, dt, events, tail_s=rig.config.tail_s)
    frames = FrameSchedule(rig.config.fps)
    on_frame = None if progress is None else (lambda n, t: progress(n, t, env.success))
    state: dict[str, EpisodeOutcome] = {}
    if wall:
        view: Any = SnapshotSceneView(rig.fk_action)
        view.publish(0.0, obs.qpos, env.object_state())
    else:
        view = EnvSceneView(env, rig.fk_action)

    def on_tick(k: int, t: float, q: np.ndarray | None, late: float = 0.0) -> bool:
        assert q is not None, "uttg-record starts every episode from the sim's known position"
        env.set_command(q)
        applied = env.command  # clipped into the robot's range: what the dataset stores as the action
        t_next = t + dt
        for n, tf in frames.due(t_next):
            env.advance_to(tf)
            measured = env.observe(render=False).qpos
            pipe.put(FrameSnapshot(n, tf, env.data.qpos.copy(), measured, applied))
            log.frame_t.append(tf)
        status = env.advance_to(t_next)
        if wall:
            view.publish(t_next, env.observe(render=False).qpos, env.object_state())
        failure = source.failure() or driver.failure() or _pipe_failure(pipe)
        outcome = controller.step(t_next, q, source.finished(), failure, status.reason if status.done else None)
        if not controller.feeding:
            pipeline.feeding = False
        if outcome is not None:
            state["outcome"] = outcome
        return outcome is not None

    started = time.perf_counter()
    context = EpisodeContext(spec.index, spec.seed, view, scene)
    pipe_error: BaseException | None = None
    # on the wall clock: the garbage collection and the thread switch interval are set up before its epoch
    with responsive_threads() if wall else contextlib.nullcontext():
        pipe = _frame_pipe(rig, sink, on_frame, wall)
        try:
            if isinstance(driver, WallClockDriver):
                driver.clock.start()  # before the source drops what arrived meanwhile: later arrivals carry it
                driver.start_episode(0.0, obs.qpos, log, context)
                driver.planner.wait_first_ticks()  # the episode starts planned, not resting at its first ticks
                _run_wall(driver, on_tick, events or controller.events)
            else:
                driver.start_episode(0.0, obs.qpos, log, context)
                driver.run(on_tick)
        except BaseException:
            with contextlib.suppress(BaseException):
                pipe.close()
            raise
        finally:
            pipeline.stop()
    try:
        pipe.close()
    except BaseException as err:  # noqa: BLE001 - raised below, after the planner is told
        pipe_error = err
    follower_stats, late_results = pipeline.planner.end()
    pipeline.record(late_results, env.time)
    if isinstance(driver, WallClockDriver) and driver.servo_error is not None:
        raise driver.servo_error
    if pipe_error is not None:
        raise pipe_error
    outcome = state["outcome"]
    status = env.status()
    return EpisodeResult(
        index=spec.index,
        seed=spec.seed,
        clock=driver.kind,
        reason=outcome.reason,
        discard=outcome.discard,
        stop_session=outcome.stop_session,
        frames=pipe.frames,
        sim_s=env.time,
        wall_s=time.perf_counter() - started,
        success=status.success,
        max_reward=status.max_reward,
        scene=scene,
        log=log,
        follower_stats=follower_stats,
        source_stats=dict(source.stats),
        counters={**pipeline.counters(), "clipped_commands": status.clipped_commands},
    )


def _run_wall(driver: WallClockDriver, on_tick: OnTick, events: EpisodeEvents) -> None:
    """Start the threads and wait for the servo; the calling thread only waits, so signals stay responsive."""
    driver.start(on_tick)
    try:
        while driver.running:
            driver.join(timeout=0.1)
    finally:
        if driver.running:  # interrupted while waiting: let the servo see the flag and end the episode
            events.request("interrupt")
            driver.join()
        driver.stop()


def _pipe_failure(pipe: FramePipe | _ProcessPipe) -> str | None:
    if pipe.error is not None:
        return f"recording frames failed: {type(pipe.error).__name__}: {pipe.error}"
    return None
