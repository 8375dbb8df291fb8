"""Episodes on the wall clock: servo thread at the output rate, frames aside, watchdog, failures, interrupts."""

from __future__ import annotations

import os
import threading

import numpy as np
import pytest

import uttg_collect.envs  # noqa: F401
from tests.pipeline.helpers import WaveSource
from uttg_collect import metrics
from uttg_collect.kinematics import load_robot
from uttg_collect.pipeline.clocks import WallClock
from uttg_collect.pipeline.episode import EpisodeSpec
from uttg_collect.pipeline.episode_end import EpisodeEvents
from uttg_collect.pipeline.episode_loop import run_episode
from uttg_collect.pipeline.frames import ListSink
from uttg_collect.pipeline.priority import make_servo_realtime
from uttg_collect.pipeline.rig import Rig, RigConfig
from uttg_collect.settings import GeneratorSettings

HOME = load_robot("aloha").home_action


def _run(source, time_limit: float, events: EpisodeEvents | None = None, **kwargs):
    clock = WallClock()
    rig = Rig(RigConfig(robot="aloha", **{"cameras": (), **kwargs}), source)
    rig.open_source(clock.now)
    sink = ListSink()
    try:
        return run_episode(rig, EpisodeSpec(0, 0, time_limit), sink, events, clock=clock), sink
    finally:
        rig.close()


def test_servo_ticks_on_the_wall_clock_and_frames_are_all_kept() -> None:
    source = WaveSource(HOME, amplitude=0.3, duration_s=5.0)
    result, sink = _run(source, 1.0, fps=20, cameras=("top",), width=64, height=48)
    t, q = result.log.commands()
    assert result.clock == "wall" and result.reason == "time limit"
    assert len(t) == 200 and np.allclose(np.diff(t), 0.005)
    # the commands: within the limits, and following the operator with the smooth preset's lag (~70 ms; a
    # loaded machine adds underruns, during which the command runs on toward the plan's rest)
    limits = load_robot("aloha").action_limits()
    assert metrics.limit_violations(q, 0.005, limits) == 0 and result.counters["guard_acted"] == 0
    ref_t = np.arange(0.4, 0.8, 0.04)
    ref_q = np.array([source.target(ti)[:1] for ti in ref_t])
    fit = metrics.latency(t, q[:, :1], ref_t, ref_q, max_lag=0.2)
    assert 0.03 < fit.latency < 0.15 and fit.error < 0.01
    assert np.abs(q[:, 1:] - HOME[1:]).max() < 1e-3  # the other joints stay home
    # an underrun is sent from the published plan (never held); on an idle machine there are (almost) none
    assert result.counters["command_underruns"] == result.counters["underrun_plan_ticks"] < 20
    late = np.asarray(result.log.command_late)
    assert np.median(late) < 1e-3 and late.max() < 0.05  # loose: the CI machine is shared
    assert result.frames == 20 == len(sink.frames) and sink.frames[-1].images["top"].shape == (48, 64, 3)
    assert 0.95 < result.wall_s < 3.0


def test_a_stall_comes_to_rest_within_the_limits_is_counted_once_and_input_resumes() -> None:
    """No input: every plan ends at rest, so the command stops by itself (within the limits, well before the
    watchdog's timeout); the watchdog counts and logs the stall."""
    source = WaveSource(HOME, amplitude=0.3, duration_s=5.0, gap=(0.4, 1.3))
    result, _ = _run(source, 1.8, generator=GeneratorSettings(watchdog_s=0.3))
    assert result.counters["watchdog_stalls"] == 1
    t, q = result.log.commands()
    limits = load_robot("aloha").action_limits()
    assert metrics.limit_violations(q, 0.005, limits) == 0
    during = (t > 0.65) & (t < 1.3)  # the last input was stamped 0.36 s: at rest 0.3 s later
    assert np.abs(np.diff(q[during], axis=0)).max() < 1e-9
    assert abs(q[during][0, 0] - source.target(0.36)[0]) < 0.05  # where the operator stopped
    after = t > 1.5
    assert np.abs(np.diff(q[after], axis=0)).max() > 1e-5  # moving again


def test_source_failure_ends_the_episode_at_rest() -> None:
    result, _ = _run(WaveSource(HOME, amplitude=0.3, duration_s=5.0, fail_at=0.5), 5.0, tail_s=0.1)
    assert result.reason.startswith("source failed: test source unplugged")
    _, q = result.log.commands()
    assert np.abs(q[-1] - q[-2]).max() < 1e-6 and result.wall_s < 4.0


def test_interrupt_discards_the_episode() -> None:
    events = EpisodeEvents()
    threading.Timer(0.3, events.request, args=("interrupt",)).start()
    result, _ = _run(WaveSource(HOME, duration_s=5.0), 5.0, events)
    assert result.reason == "interrupted" and result.discard and result.stop_session
    assert result.wall_s < 2.0


def test_live_sources_are_refused_on_the_sim_clock() -> None:
    from uttg_collect.pipeline.session import RecordingSession, SessionSettings

    source = WaveSource(HOME, live=True)
    rig = Rig(RigConfig(robot="aloha", cameras=()), source)
    try:
        with pytest.raises(ValueError, match="wall clock"):
            RecordingSession(rig, SessionSettings(clock="sim"))
    finally:
        rig.env.close()


def test_pose_stream_drives_the_robot_through_ik() -> None:
    import socket
    import time

    from uttg_collect.sources.pose_codec import encode
    from uttg_collect.sources.pose_stream import PoseStreamSource

    source = PoseStreamSource(port=0, rate_hz=30.0)
    clock = WallClock()
    rig = Rig(RigConfig(robot="aloha", cameras=()), source)
    rig.open_source(clock.now)
    start = rig.fk_action(HOME)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def send() -> None:  # 3 s of stream: covers the 1.8 s episode whenever it starts
        for k in range(90):
            poses = start.copy()
            poses[1, 1, 3] += 0.04 * np.sin(np.pi * k / 45)  # right TCP sideways and back
            sock.sendto(encode(1000 + k, 50.0 + k / 30, poses, [0.1, 0.8]), source.address)
            if k == 10:
                sock.sendto(b'{"seq": 5, "poses": "garbage"}', source.address)
            time.sleep(1 / 30)

    rig.planner_process()  # started before the sender: its start-up takes a second
    sender = threading.Thread(target=send)
    sender.start()
    try:
        result = run_episode(rig, EpisodeSpec(0, 0, 1.8), None, clock=clock)
    finally:
        sender.join()
        sock.close()
        rig.close()
    arrays = result.log.arrays()
    accepted = np.isin(arrays["target_status"], (0, 1))
    assert accepted.sum() >= 30 and source.stats["dropped_malformed"] == 1
    assert np.all(arrays["input_stamp"][accepted] <= arrays["input_arrival"][accepted] + 1e-9)  # mapped clock
    _, q = result.log.commands()
    assert np.ptp(q[:, 7]) > 0.02  # the right waist followed the sideways motion
    assert q[-1, 13] == pytest.approx(0.8, abs=0.05)  # gripper from the datagrams


def test_live_recording_through_the_recorder_process(tmp_path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from uttg_collect.dataset.writer import DatasetSpec
    from uttg_collect.pipeline.recorder_process import RecorderProcess

    clock = WallClock()
    rig = Rig(RigConfig(robot="aloha", cameras=("top",), width=64, height=48, fps=20), WaveSource(HOME))
    rig.open_source(clock.now)
    spec = DatasetSpec(
        "local/live", tmp_path / "ds", 20, "aloha", tuple(rig.robot.action_names), ("top",), 48, 64, "live task"
    )
    recorder = RecorderProcess(rig.env_name, rig.cameras, rig.render_config, spec, nq=rig.env.model.nq)
    try:
        result = run_episode(rig, EpisodeSpec(0, 0, 1.0), recorder, clock=clock)
        assert result.frames == 20
        assert recorder.save_episode({"scene": result.scene}, result.log.arrays()) == 0
    finally:
        recorder.close()
        rig.close()
    ds = LeRobotDataset("local/live", root=tmp_path / "ds", video_backend="pyav")
    assert ds.num_episodes == 1 and len(ds) == 20 and tuple(ds[5]["observation.images.top"].shape) == (3, 48, 64)


def _policy_after_make_servo_realtime() -> tuple[bool, int]:
    """What ``make_servo_realtime`` reports in a fresh thread, and that thread's scheduling policy after it."""
    out: list[tuple[bool, int]] = []

    def probe() -> None:
        granted = make_servo_realtime()
        out.append((granted, os.sched_getscheduler(threading.get_native_id())))

    thread = threading.Thread(target=probe)
    thread.start()
    thread.join()
    return out[0]


def test_the_servo_thread_runs_at_real_time_priority_where_the_os_allows_and_at_normal_when_off() -> None:
    granted, policy = _policy_after_make_servo_realtime()
    assert policy == (os.SCHED_FIFO if granted else os.SCHED_OTHER)  # the report is what the OS did
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # only the calling thread changed
    for realtime in (True, False):
        clock = WallClock()
        rig = Rig(
            RigConfig(robot="aloha", cameras=(), generator=GeneratorSettings(realtime=realtime)), WaveSource(HOME)
        )
        rig.open_source(clock.now)
        try:
            result = run_episode(rig, EpisodeSpec(0, 0, 0.3), ListSink(), clock=clock)
            assert result.reason == "time limit"
            assert rig.driver(clock).realtime is (realtime and granted)
        finally:
            rig.close()
