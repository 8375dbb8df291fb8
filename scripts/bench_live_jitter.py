"""Live-mode servo timing: how far each output tick's command send lands from its ideal instant.

    uv run python scripts/bench_live_jitter.py [--rate 200] [--seconds 20] [--robot aloha|franka] [--method M]
                                               [--camera] [--plugin] [--json out.json]
    # 1 kHz Franka, rapid mode re-planning at every output tick:
    uv run python scripts/bench_live_jitter.py --robot franka --rate 1000 --seconds 60 --method uttg-rapid+kf:tick=1

Runs the wall-clock pipeline (servo thread, input thread, the planner process, frame thread) and reports the
send lateness ``t_send - t_k`` (p50/p99/max) and the period jitter ``|(t_send,k+1 - t_send,k) - T|``.

- default: ``uttg-record``'s loop with the scripted operator of the robot's task (the env simulated in
  lock-step with the wall clock); ``--camera`` also renders and encodes one 640x480 camera at 50 fps meanwhile;
- ``--plugin``: LeRobot's own ``lerobot-teleoperate`` loop (``teleop_loop``, 30 fps) with the ``uttg``
  teleoperator fed by a leader arm (the plugin tests' simulated leader: a ramp plus a 1 Hz sine, read at
  50 Hz) driving a camera-less ``uttg_sim_aloha``; the servo ticks are those of the teleoperator's servo thread.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import logging
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("HF_HUB_OFFLINE", "1")

import uttg_collect.envs  # noqa: F401  (headless GL before mujoco)
from uttg_collect.pipeline.clocks import WallClock
from uttg_collect.pipeline.episode import EpisodeSpec
from uttg_collect.pipeline.episode_loop import run_episode
from uttg_collect.pipeline.priority import make_servo_realtime
from uttg_collect.pipeline.rig import Rig, RigConfig
from uttg_collect.settings import GeneratorSettings
from uttg_collect.sources.scripted.operator import ScriptedSource


def baseline(rate: float, seconds: float = 3.0, realtime: bool = False) -> dict:
    """The machine's own scheduling noise: lateness of a bare sleep_until loop, nothing else running (on a
    thread of its own, at the servo's real-time priority when ``realtime``)."""
    out: dict = {}

    def loop() -> None:
        out["realtime"] = realtime and make_servo_realtime()
        clock = WallClock()
        clock.start()
        late = 1e3 * np.array([clock.sleep_until(k / rate) for k in range(1, int(seconds * rate))])
        out.update(
            p50=float(np.percentile(late, 50)),
            p99=float(np.percentile(late, 99)),
            max=float(late.max()),
            over_1ms=int(np.sum(late > 1.0)),
            over_2ms=int(np.sum(late > 2.0)),
        )

    thread = threading.Thread(target=loop)
    thread.start()
    thread.join()
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, default=200.0, help="output (servo) rate [Hz]")
    parser.add_argument("--seconds", type=float, default=20.0, help="measured time (scripted episodes, repeated)")
    parser.add_argument("--method", default="uttg-smooth")
    parser.add_argument("--robot", default="aloha", help="robot parameter file (its default env and task)")
    parser.add_argument("--camera", action="store_true", help="record one 640x480 camera at 50 fps meanwhile")
    parser.add_argument("--plugin", action="store_true", help="lerobot-teleoperate's loop with the uttg teleoperator")
    parser.add_argument("--no-realtime", action="store_true", help="--generator.realtime=false (normal priority)")
    parser.add_argument(
        "--bare", action="store_true", help="only the bare sleep loop, for --seconds (what the machine itself allows)"
    )
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    load_before = os.getloadavg()
    if args.bare:
        bare = baseline(args.rate, args.seconds, realtime=not args.no_realtime)
        print(
            f"bare sleep loop, {args.seconds:g} s at {args.rate:g} Hz, real-time {bare['realtime']}: p50 {bare['p50']:.3f} "
            f"ms, p99 {bare['p99']:.3f} ms, max {bare['max']:.2f} ms; {bare['over_1ms']} ticks > 1 ms late, "
            f"{bare['over_2ms']} > 2 ms; load {load_before[0]:.2f} -> {os.getloadavg()[0]:.2f}"
        )
        return 0
    bare = baseline(args.rate)
    if args.plugin:
        late, send_times, measured = plugin_ticks(args.rate, args.seconds, args.method, not args.no_realtime)
        return report(args, late, send_times, measured, load_before, bare)
    cameras = ("top",) if args.camera else ()
    rig = Rig(
        RigConfig(
            robot=args.robot,
            generator=GeneratorSettings(method=args.method, rate_out=args.rate, realtime=not args.no_realtime),
            fps=50,
            cameras=cameras,
        ),
        ScriptedSource(25.0),
    )
    clock = WallClock()
    rig.open_source(clock.now)
    sink = None
    if args.camera:  # as uttg-record does on the wall clock: render and write in a recorder process
        from uttg_collect.dataset.writer import DatasetSpec
        from uttg_collect.pipeline.recorder_process import RecorderProcess

        spec = DatasetSpec(
            "local/jitter",
            Path(tempfile.mkdtemp()) / "ds",
            50,
            args.robot,
            tuple(rig.robot.action_names),
            cameras,
            480,
            640,
            "jitter",
        )
        sink = RecorderProcess(rig.env_name, cameras, rig.render_config, spec, nq=rig.env.model.nq)
    rig.planner_process()
    late, send_times, measured, episode = [], [], 0.0, 0
    try:
        while measured < args.seconds:
            length = min(12.0, args.seconds - measured)
            result = run_episode(rig, EpisodeSpec(episode, episode, length), sink, clock=clock)
            t, _ = result.log.commands()
            lateness = np.asarray(result.log.command_late)
            late.append(lateness[1:])  # tick 0 waits for the thread start-up
            send_times.append((t + lateness)[1:])
            measured += result.sim_s
            episode += 1
            if sink is not None:
                sink.discard_episode()
    finally:
        if sink is not None:
            sink.close()
        rig.close()
    return report(args, late, send_times, measured, load_before, bare)


def plugin_ticks(rate: float, seconds: float, method: str, realtime: bool) -> tuple[list, list, float]:
    """Lateness and send times of the uttg teleoperator's servo ticks under ``lerobot-teleoperate``'s loop."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the plugin tests' simulated leader arm
    from lerobot.processor import make_default_processors
    from lerobot.scripts.lerobot_teleoperate import teleop_loop

    from tests.lerobot_plugin.config_plugin_test_leader import PluginTestLeaderConfig
    from uttg_collect.lerobot_plugin import UttgSimAloha, UttgSimAlohaConfig
    from uttg_collect.lerobot_plugin.config_uttg import UttgConfig
    from uttg_collect.lerobot_plugin.inner_choices import InnerLeaderSourceConfig
    from uttg_collect.lerobot_plugin.uttg import Uttg
    from uttg_collect.settings import GeneratorSettings

    calibration = Path(tempfile.mkdtemp())
    robot = UttgSimAloha(UttgSimAlohaConfig(cameras={}, calibration_dir=calibration))
    robot.connect()
    rest = {f"{name}.pos": float(v) for name, v in zip(robot.action_keys, robot.home_action, strict=True)}
    leader = PluginTestLeaderConfig(rest=rest, velocity=0.0, amplitude=0.2, calibration_dir=calibration)
    teleop = Uttg(
        UttgConfig(
            source=InnerLeaderSourceConfig(teleop=leader),
            generator=GeneratorSettings(method=method, rate_out=rate, realtime=realtime),
            calibration_dir=calibration,
        )
    )
    teleop.connect()
    ticks: list[tuple[float, float]] = []
    pipeline = teleop._session.clock.pipeline
    command = pipeline.command

    def timed(k: int, t: float, late: float | None = None):
        ticks.append((t, 0.0 if late is None else late))
        return command(k, t, late)

    pipeline.command = timed
    try:
        teleop_action, robot_action, robot_observation = make_default_processors()
        with contextlib.redirect_stdout(io.StringIO()):  # its per-iteration loop-time lines
            teleop_loop(
                teleop, robot, robot.config.fps, teleop_action, robot_action, robot_observation, duration=seconds + 1.0
            )
    finally:
        teleop.disconnect()
        robot.disconnect()
    t, lateness = np.array(ticks[len(ticks) // (int(seconds) + 1) :]).T  # the first second: connecting
    return [lateness], [t + lateness], float(t[-1] - t[0])


def report(args, late: list, send_times: list, measured: float, load_before, bare: dict) -> int:
    lateness_ms = 1e3 * np.concatenate(late)
    period_err_ms = 1e3 * np.abs(np.concatenate([np.diff(s) for s in send_times]) - 1.0 / args.rate)
    report = {
        "rate_hz": args.rate,
        "seconds": measured,
        "ticks": int(lateness_ms.size),
        "camera": bool(args.camera),
        "loop": "lerobot-teleoperate + uttg teleoperator" if args.plugin else "uttg-record",
        "robot": "aloha" if args.plugin else args.robot,
        "method": args.method,
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "cpus": os.cpu_count(),
        "load_avg_before": load_before,
        "load_avg_after": os.getloadavg(),
        "lateness_ms": {
            "p50": float(np.percentile(lateness_ms, 50)),
            "p99": float(np.percentile(lateness_ms, 99)),
            "p999": float(np.percentile(lateness_ms, 99.9)),
            "max": float(lateness_ms.max()),
        },
        "period_jitter_ms": {
            "p50": float(np.percentile(period_err_ms, 50)),
            "p99": float(np.percentile(period_err_ms, 99)),
            "max": float(period_err_ms.max()),
        },
        "ticks_over_1ms": int((lateness_ms > 1.0).sum()),
        "ticks_over_2ms": int((lateness_ms > 2.0).sum()),
        "bare_loop_lateness_ms": bare,
    }
    lat, per = report["lateness_ms"], report["period_jitter_ms"]
    print(
        f"{report['loop']}: {report['ticks']} ticks at {args.rate:g} Hz{' + camera' if args.camera else ''}: lateness p50 "
        f"{lat['p50']:.3f} ms, p99 {lat['p99']:.3f} ms, max {lat['max']:.2f} ms; period jitter p99 "
        f"{per['p99']:.3f} ms; {report['ticks_over_1ms']} ticks > 1 ms late, {report['ticks_over_2ms']} > 2 ms "
        f"(bare sleep loop on this machine: "
        f"p99 {bare['p99']:.3f} ms, max {bare['max']:.2f} ms; load {load_before[0]:.2f})"
    )
    if args.json:
        args.json.write_text(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
