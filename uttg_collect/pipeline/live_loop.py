"""One episode on the wall clock: live input, a servo thread at the output rate, frames recorded aside.

Threads (the calling thread only waits, so signal handlers and keys stay responsive):

- input: polls the source, runs the input stage (IK for poses) and queues joint targets;
- planner: pushes the queued targets into the follower (planning on each input, as in the paper; the
  watchdog looks here) and samples it ``command_lookahead_s`` ahead of the wall clock into a command buffer
  (the generator plans inside ``state()``);
- servo (``uttg-servo``): at each tick ``t_k`` it sends the buffered command for ``t_k``, steps the sim to
  ``t_k+1``, snapshots any dataset frame due and publishes the scene. Sending precomputed commands keeps
  the send instant on the grid whatever a plan costs (a slow plan is absorbed by the buffer; if it runs
  dry the last command is held and counted); the price is the lookahead in latency (10 ms by default);
- frames (:mod:`frame_pipe`): renders each frame snapshot and hands it to the sink, so slow rendering or
  encoding never delays a tick. Snapshots are small and queue unbounded: no frame is ever dropped, the
  frame thread just catches up after the episode.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import queue
import threading
import time

import numpy as np

from uttg_collect.pipeline.clocks import WallClock, responsive_threads
from uttg_collect.pipeline.episode import EpisodeResult, EpisodeSpec, ProgressFn, follower_summary
from uttg_collect.pipeline.episode_end import EpisodeController, EpisodeEvents, EpisodeOutcome
from uttg_collect.pipeline.feed import push_target
from uttg_collect.pipeline.frame_pipe import FramePipe, FrameSnapshot
from uttg_collect.pipeline.frames import FrameSchedule, FrameSink
from uttg_collect.pipeline.rig import Rig
from uttg_collect.pipeline.scene_view import SnapshotSceneView
from uttg_collect.pipeline.sim_loop import new_log, reset_scene
from uttg_collect.pipeline.watchdog import InputWatchdog
from uttg_collect.sources.base import EpisodeContext

logger = logging.getLogger(__name__)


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
    obs = reset_scene(rig, spec)
    scene = env.scene_state()
    follower = rig.new_follower()
    follower.reset(0.0, obs.qpos)
    log = new_log(rig)
    stage.reset(obs.qpos, log)
    view = SnapshotSceneView(rig.fk_action)
    view.publish(0.0, obs.qpos, env.object_state())
    dt = 1.0 / rig.config.output_rate
    controller = EpisodeController(spec.time_limit_s, dt, events, tail_s=rig.config.tail_s)
    watchdog = InputWatchdog(rig.config.watchdog_s)
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    stop = threading.Event()
    state: dict = {"outcome": None}

    def input_loop() -> None:
        while not stop.is_set():
            samples = source.poll(clock.now())
            for sample in samples:
                converted = stage.process(sample)
                if converted[2] is not None:
                    inbox.put(converted)
            if not samples:
                source.wait(0.002)

    lookahead = max(1, int(round(rig.config.command_lookahead_s / dt)))
    planned: collections.deque[tuple[int, np.ndarray]] = collections.deque()
    counters = {"command_underruns": 0}

    def planner_loop() -> None:
        k, was_stalled = 0, False
        while not stop.is_set():
            horizon = int(clock.now() / dt) + lookahead
            while k <= horizon and not stop.is_set():
                while True:
                    try:
                        row, stamp, target = inbox.get_nowait()
                    except queue.Empty:
                        break
                    if controller.feeding:
                        push_target(follower, log, watchdog, clock.now(), row, stamp, target)
                stalled = controller.feeding and watchdog.stalled(clock.now())
                if stalled and not was_stalled:
                    logger.warning("no input for %.2f s: the command comes to rest until input resumes",
                                   watchdog.timeout_s)
                was_stalled = stalled
                planned.append((k, follower.state(k * dt)[0]))
                k += 1
            clock.sleep_until((k - lookahead) * dt, spin=False)

    def servo_loop() -> None:
        frames = FrameSchedule(rig.config.fps)
        q = obs.qpos.copy()  # at rest where the follower was reset; the planner's tick 0 is the same
        k = 0
        while True:
            t = k * dt
            late = clock.sleep_until(t)
            while planned and planned[0][0] < k:
                planned.popleft()
            if planned and planned[0][0] == k:
                q = planned.popleft()[1]
            elif k > 0:
                counters["command_underruns"] += 1  # the planner fell behind: hold the last command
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
            failure = (source.failure() or _thread_failure(inputs, "input") or _thread_failure(planner, "planner")
                       or _pipe_failure(pipe))
            outcome = controller.step(t_next, q, source.finished(), failure, status.reason if status.done else None)
            if outcome is not None:
                state["outcome"] = outcome
                return
            k += 1

    inputs = _Worker("uttg-input", input_loop)
    planner = _Worker("uttg-planner", planner_loop)
    servo = _Worker("uttg-servo", servo_loop)
    source.start_episode(EpisodeContext(spec.index, spec.seed, view, scene))
    on_frame = None if progress is None else (lambda n, t: progress(n, t, env.success))
    started = time.perf_counter()
    with responsive_threads():
        pipe = FramePipe(env.model, rig.cameras, rig.render_config, sink, on_frame, maxsize=0)
        clock.start()
        inputs.start()
        planner.start()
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
            planner.join(timeout=2.0)
            source.stop_episode()
            with contextlib.suppress(BaseException):
                pipe.close()
    for worker in (servo, planner):
        if worker.error is not None:
            raise worker.error
    if pipe.error is not None:
        raise pipe.error
    outcome: EpisodeOutcome = state["outcome"]
    status = env.status()
    wall = time.perf_counter() - started
    return EpisodeResult(
        index=spec.index, seed=spec.seed, clock="wall", reason=outcome.reason, discard=outcome.discard,
        stop_session=outcome.stop_session, frames=pipe.frames, sim_s=env.time, wall_s=wall,
        success=status.success, max_reward=status.max_reward, scene=scene, log=log,
        follower_stats=follower_summary(follower), source_stats=dict(source.stats),
        counters={"input_rejected": stage.rejected, "watchdog_stalls": watchdog.stalls,
                  "clipped_commands": status.clipped_commands, **counters},
    )


def _pipe_failure(pipe: FramePipe) -> str | None:
    if pipe.error is not None:
        return f"recording frames failed: {type(pipe.error).__name__}: {pipe.error}"
    return None


def _thread_failure(worker: _Worker, what: str) -> str | None:
    if worker.error is not None:
        return f"{what} thread failed: {type(worker.error).__name__}: {worker.error}"
    return None
