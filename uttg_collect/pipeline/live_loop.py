"""One episode on the wall clock: live input, a servo thread at the output rate, planning aside.

- input thread: polls the source, runs the input stage (IK for poses) and pushes the joint targets to the
  planner as they come (planning on each input, as in the paper);
- planner process (:mod:`planner_process`): owns the follower and samples it ``command_lookahead_s`` ahead
  of the wall clock (20 ms by default) into a shared command ring, so a slow plan never delays a tick (nor
  holds the GIL);
- servo thread (``uttg-servo``): at each tick ``t_k`` it sends the command of tick ``k``; if the planner fell
  behind (counted as an underrun) it evaluates the plan the planner published (:mod:`plan_board`) itself, so
  the command continues toward the plan's rest instead of holding and jumping; every command passes the
  output guard (:mod:`command_output`); then it steps the sim to ``t_k+1``, snapshots any dataset frame due,
  publishes the scene, and lets the watchdog and the episode controller look;
- frames: snapshots are small and queue unbounded, so no frame is dropped and slow rendering or encoding
  never delays a tick. With a :mod:`recorder_process` as the sink they are rendered and written in that
  process (rendering keeps the GIL for milliseconds); any other sink gets them from a frame thread
  (:mod:`frame_pipe`).

The calling thread only waits, so signal handlers and keys stay responsive.
"""

from __future__ import annotations

import logging
import threading
import time

from uttg_collect.pipeline.clocks import WallClock, responsive_threads
from uttg_collect.pipeline.command_output import CommandOutput
from uttg_collect.pipeline.episode import EpisodeResult, EpisodeSpec, ProgressFn
from uttg_collect.pipeline.episode_end import EpisodeController, EpisodeEvents, EpisodeOutcome
from uttg_collect.pipeline.frame_pipe import FramePipe, FrameSnapshot
from uttg_collect.pipeline.frames import FrameSchedule, FrameSink
from uttg_collect.pipeline.recorder_process import RecorderProcess
from uttg_collect.pipeline.rig import Rig
from uttg_collect.pipeline.scene_view import SnapshotSceneView
from uttg_collect.pipeline.sim_loop import new_log, reset_scene
from uttg_collect.pipeline.watchdog import InputWatchdog
from uttg_collect.sources.base import EpisodeContext

logger = logging.getLogger(__name__)

ACCEPTED = ("accepted", "clipped")


class _ProcessPipe:
    """Frames through a :class:`~uttg_collect.pipeline.recorder_process.RecorderProcess` (render + write there)."""

    def __init__(self, recorder: RecorderProcess, on_frame) -> None:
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


def frame_pipe(rig: Rig, sink, on_frame):
    """Where snapshots go: a recorder process renders and writes them itself; any other sink gets frames
    rendered on a thread of this process (:class:`FramePipe`)."""
    if isinstance(sink, RecorderProcess):
        return _ProcessPipe(sink, on_frame)
    return FramePipe(rig.env.model, rig.cameras, rig.render_config, sink, on_frame, maxsize=0)


class _Worker(threading.Thread):
    """A daemon thread that records the exception that ended it."""

    def __init__(self, name: str, target) -> None:
        super().__init__(name=name, daemon=True)
        self._target_fn = target
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            self._target_fn()
        except BaseException as err:  # noqa: BLE001 - reported to the episode, never lost
            self.error = err
            logger.exception("%s thread failed", self.name)


def run_episode_live(
    rig: Rig,
    spec: EpisodeSpec,
    sink: FrameSink | None = None,
    events: EpisodeEvents | None = None,
    progress: ProgressFn | None = None,
    clock: WallClock | None = None,
) -> EpisodeResult:
    """Run one episode in real time (see module docstring)."""
    env, source, stage = rig.env, rig.source, rig.input_stage
    clock = clock or WallClock()
    planner = rig.planner_process()
    obs = reset_scene(rig, spec)
    scene = env.scene_state()
    log = new_log(rig)
    stage.reset(obs.qpos, log)
    view = SnapshotSceneView(rig.fk_action)
    view.publish(0.0, obs.qpos, env.object_state())
    dt = 1.0 / rig.config.output_rate
    controller = EpisodeController(spec.time_limit_s, dt, events, tail_s=rig.config.tail_s)
    watchdog = InputWatchdog(rig.config.watchdog_s)
    stop = threading.Event()
    state: dict = {"outcome": None}
    counters = {"stale_inputs": 0}
    output = CommandOutput(rig.planning_limits, rig.limits, dt)
    output.reset(obs.qpos)

    def input_loop() -> None:
        while not stop.is_set():
            now = clock.now()
            samples = source.poll(now)
            for sample in samples:
                if sample.t_arrival > now + 1e-3:  # stamped on the previous episode's clock: stale
                    counters["stale_inputs"] += 1
                    continue
                index, stamp, row = stage.prepare(sample)
                if row.reason is not None or not controller.feeding:
                    continue
                if row.target is not None:
                    planner.push(index, stamp, row.target)
                else:  # a pose sample: IK in the planner process
                    planner.push_pose(index, stamp, row.poses, row.gripper)
            if not samples:
                source.wait(0.002)

    def record_pushes(results: list[tuple], now: float) -> None:
        for index, status, target, pos_err, rot_err, reason in results:
            row = log.inputs[index]
            if target is not None:
                row.target, row.ik_pos_err_mm, row.ik_rot_err_deg = target, pos_err, rot_err
            if reason is not None:
                stage.reject(row, reason)
            log.set_status(index, status)
            if status in ACCEPTED:
                watchdog.feed(now)

    def servo_loop() -> None:
        frames = FrameSchedule(rig.config.fps)
        k, was_stalled = 0, False
        while True:
            t = k * dt
            late = clock.sleep_until(t)
            planner.board.begin_tick(k)
            planned = planner.command(k)
            q = output.send(*planned) if planned is not None else output.continue_plan(planner.board, t)
            planner.board.mark_sent(k)
            env.set_command(q)
            applied = env.command
            log.add_command(t, q, late)
            t_next = t + dt
            for n, tf in frames.due(t_next):
                env.advance_to(tf)
                measured = env.observe(render=False).qpos
                pipe.put(FrameSnapshot(n, tf, env.data.qpos.copy(), measured, applied))
                log.frame_t.append(tf)
            status = env.advance_to(t_next)
            view.publish(t_next, env.observe(render=False).qpos, env.object_state())
            record_pushes(planner.results(), t_next)
            stalled = controller.feeding and watchdog.stalled(t_next)
            if stalled and not was_stalled:
                logger.warning("no input for %.2f s: the command comes to rest until input resumes", watchdog.timeout_s)
            was_stalled = stalled
            failure = (source.failure() or _thread_failure(inputs, "input") or _pipe_failure(pipe)
                       or _planner_failure(planner))
            outcome = controller.step(t_next, q, source.finished(), failure, status.reason if status.done else None)
            if outcome is not None:
                state["outcome"] = outcome
                return
            k += 1

    inputs = _Worker("uttg-input", input_loop)
    servo = _Worker("uttg-servo", servo_loop)
    on_frame = None if progress is None else (lambda n, t: progress(n, t, env.success))
    started = time.perf_counter()
    with responsive_threads():
        pipe = frame_pipe(rig, sink, on_frame)
        clock.start()  # before the source drops what arrived meanwhile: later arrivals carry this epoch
        source.start_episode(EpisodeContext(spec.index, spec.seed, view, scene))
        planner.start_episode(obs.qpos, clock.epoch)
        inputs.start()
        servo.start()
        try:
            while servo.is_alive():
                servo.join(timeout=0.1)
        finally:
            stop.set()
            if servo.is_alive():  # interrupted while waiting: let the servo see the flag and end the episode
                (events or controller.events).request("interrupt")
                servo.join()
            inputs.join(timeout=2.0)
            source.stop_episode()
            pipe_error = None
            try:
                pipe.close()
            except BaseException as err:  # noqa: BLE001 - raised below, after the planner is told
                pipe_error = err
    follower_stats, late_results = planner.end_episode()
    record_pushes(late_results, env.time)
    if servo.error is not None:
        raise servo.error
    if pipe_error is not None:
        raise pipe_error
    outcome: EpisodeOutcome = state["outcome"]
    status = env.status()
    wall = time.perf_counter() - started
    return EpisodeResult(
        index=spec.index, seed=spec.seed, clock="wall", reason=outcome.reason, discard=outcome.discard,
        stop_session=outcome.stop_session, frames=pipe.frames, sim_s=env.time, wall_s=wall,
        success=status.success, max_reward=status.max_reward, scene=scene, log=log,
        follower_stats=follower_stats, source_stats=dict(source.stats),
        counters={"input_rejected": stage.rejected, "watchdog_stalls": watchdog.stalls,
                  "clipped_commands": status.clipped_commands, **counters, **output.counters()},
    )


def _pipe_failure(pipe: FramePipe) -> str | None:
    if pipe.error is not None:
        return f"recording frames failed: {type(pipe.error).__name__}: {pipe.error}"
    return None


def _planner_failure(planner) -> str | None:
    if planner.error is not None:
        return f"planner failed: {planner.error}"
    if not planner.alive:
        return "the planner process exited"
    return None


def _thread_failure(worker: _Worker, what: str) -> str | None:
    if worker.error is not None:
        return f"{what} thread failed: {type(worker.error).__name__}: {worker.error}"
    return None
