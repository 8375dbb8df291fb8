"""``uttg_servo`` under LeRobot's loop: servo send lateness, and UTTG vs LeRobot's ``ActionInterpolator`` on
policy-rate (ACT-like, chunked) actions, side by side in one run.

    uv run python scripts/bench_servo.py [--seconds 60] [--rate-out 210] [--rate-in 30] [--method SPEC | --mode M]
                                         [--camera 480x640] [--no-realtime] [--json out.json]

- LeRobot's own loop: ``lerobot-teleoperate``'s ``teleop_loop`` at ``--rate-in`` (30 fps): every iteration
  ``robot.get_observation()`` (the camera's 640x480 frame included), ``get_action()``, ``robot.send_action()``.
- The actions are a chunked policy's: a smooth reference motion, each chunk of ``--chunk`` actions carrying
  its own prediction error (constant within a chunk, drawn anew for the next one, as ACT without temporal
  ensembling behaves), plus a little per-action noise. They come from a small LeRobot ``Teleoperator`` that
  plays them back, so the loop is LeRobot's own.
- The robot: ``uttg_servo`` in front of the tests' fake serial-bus robot (Franka's 8 actions, a 0.3 ms bus
  transaction per write or read, first-order motors, a camera reader thread at 30 fps), in the servo process.
- Baseline: the same actions, at their send times, through ``lerobot.utils.action_interpolator.ActionInterpolator``
  with multiplier ``rate_out / rate_in`` (what ``lerobot-rollout --interpolation_multiplier`` sends), one
  interpolated action per ``1 / rate_out``. Needs an integer ratio (210 = 7 x 30); otherwise only timing is
  reported.
- Metrics (``uttg_collect.metrics``, arm joints, the first 2 s skipped): MAV (mean |second difference| /
  dt^2), jerk RMS (third difference / dt^3), latency (the lag minimizing the mean distance to the actions);
  servo send lateness = write start - the tick's instant, measured in the servo process.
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
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault("HF_HUB_OFFLINE", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the tests' fake serial-bus robot

from lerobot.teleoperators.config import TeleoperatorConfig
from lerobot.teleoperators.teleoperator import Teleoperator

SKIP_S = 2.0
#: ACT-like artefacts of the policy's actions: each chunk's own offset, and per-action jitter [rad, 1 sigma]
CHUNK_ERROR_RAD = 0.02
STEP_NOISE_RAD = 0.002
#: the operating point docs/servo.md recommends for policies: uttg-fast with more smoothing (mu 0.6) and the
#: predictor leading by 2 input periods (the planner process's 20 ms lookahead and the smoothing lag)
POLICY_METHOD = "uttg-fast:mu=0.6:horizon_periods=2"  # start-up: the point-to-point move from the measured position, the first chunk


@dataclass(kw_only=True)
class ChunkPlayerConfig(TeleoperatorConfig):
    """Not registered: the bench builds the device itself."""


class ChunkPlayer(Teleoperator):
    """Plays precomputed policy actions, one per ``get_action`` (LeRobot's loop paces the calls)."""

    config_class = ChunkPlayerConfig
    name = "uttg_bench_chunk_player"

    def __init__(self, config: ChunkPlayerConfig, keys: list[str], actions: np.ndarray) -> None:
        super().__init__(config)
        self.keys, self.actions, self.calls = keys, actions, 0

    @property
    def action_features(self) -> dict:
        return dict.fromkeys(self.keys, float)

    @property
    def feedback_features(self) -> dict:
        return {}

    @property
    def is_connected(self) -> bool:
        return True

    @property
    def is_calibrated(self) -> bool:
        return True

    def connect(self, calibrate: bool = True) -> None:
        """Nothing to connect."""

    def calibrate(self) -> None:
        """Nothing to calibrate."""

    def configure(self) -> None:
        """Nothing to configure."""

    def get_action(self) -> dict[str, float]:
        row = self.actions[min(self.calls, len(self.actions) - 1)]
        self.calls += 1
        return dict(zip(self.keys, row.tolist(), strict=True))

    def send_feedback(self, feedback: dict[str, Any]) -> None:
        """No feedback."""

    def disconnect(self) -> None:
        """Nothing to disconnect."""


def policy_actions(home: np.ndarray, arm: list[int], n: int, rate_in: float, chunk: int, seed: int) -> np.ndarray:
    """``(n, A)`` chunked actions around ``home`` (see module docstring); the grippers stay put."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate_in
    out = np.repeat(home[None, :], n, axis=0)
    phases = rng.uniform(0, 2 * np.pi, len(arm))
    for j, phase in zip(arm, phases, strict=True):
        reference = 0.3 * np.sin(2 * np.pi * 0.2 * t + phase) + 0.05 * np.sin(2 * np.pi * 0.6 * t + 2 * phase)
        chunk_error = np.repeat(rng.normal(0.0, CHUNK_ERROR_RAD, n // chunk + 1), chunk)[:n]
        out[:, j] += reference * np.clip(t / 1.0, 0, 1) + chunk_error + rng.normal(0.0, STEP_NOISE_RAD, n)
    return out


def interpolator_stream(t_send: np.ndarray, actions: np.ndarray, multiplier: int, rate_out: float) -> tuple:
    """What LeRobot's ActionInterpolator sends: after action k arrives (at its send time), ``multiplier``
    interpolated actions, one per 1/rate_out."""
    import torch
    from lerobot.utils.action_interpolator import ActionInterpolator

    interpolator = ActionInterpolator(multiplier=multiplier)
    times, values = [], []
    for t0, action in zip(t_send, actions, strict=True):
        interpolator.add(torch.as_tensor(action))
        j = 0
        while (value := interpolator.get()) is not None:
            times.append(t0 + j / rate_out)
            values.append(value.numpy())
            j += 1
    return np.asarray(times), np.asarray(values)


def stream_metrics(t: np.ndarray, q: np.ndarray, ref_t: np.ndarray, ref_q: np.ndarray, dt: float) -> dict:
    """MAV, jerk RMS, and the latency: the lag in [-100, 200] ms (negative: the stream leads the actions, a
    predictor's doing) minimizing the mean distance to the actions, on a 0.5 ms grid."""
    from uttg_collect.metrics import jerk_rms, mav, tracking_error_at_lag

    keep = t >= t[0] + SKIP_S
    t, q = t[keep], q[keep]
    inside = (ref_t >= t[0] + 0.1) & (ref_t + 0.2 <= t[-1])
    lags = np.arange(-0.1, 0.2, 0.0005)
    errors = [float(tracking_error_at_lag(t, q, ref_t[inside], ref_q[inside], float(lag)).mean()) for lag in lags]
    best = int(np.argmin(errors))
    return {"mav": mav(q, dt), "jerk_rms": jerk_rms(q, dt), "latency_ms": 1e3 * lags[best], "error_rad": errors[best]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--rate-out", type=float, default=210.0)
    parser.add_argument("--rate-in", type=int, default=30)
    parser.add_argument("--mode", default="fast", help="--robot.generator.mode")
    parser.add_argument(
        "--method", default=POLICY_METHOD, help="--robot.generator.method (overrides --mode; 'none': use --mode)"
    )
    parser.add_argument("--chunk", type=int, default=15, help="actions per policy chunk")
    parser.add_argument("--camera", default="480x640", help="HxW of the robot's camera, or 'none'")
    parser.add_argument("--no-realtime", action="store_true", help="--robot.generator.realtime=false (normal priority)")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)

    from lerobot.processor import make_default_processors
    from lerobot.scripts.lerobot_teleoperate import teleop_loop

    from tests.lerobot_plugin.config_fake_bus_robot import FakeBusRobotConfig
    from uttg_collect.kinematics import load_robot
    from uttg_collect.lerobot_plugin import UttgServo, UttgServoConfig
    from uttg_collect.settings import GeneratorSettings

    camera = None if args.camera == "none" else tuple(int(v) for v in args.camera.split("x"))
    model = load_robot("franka")
    arm = [i for i in range(model.action_dim) if i not in model.gripper_indices]
    tmp = Path(tempfile.mkdtemp())
    log_path = tmp / "writes.npz"
    method = None if args.method == "none" else args.method
    generator = GeneratorSettings(mode=args.mode, method=method, rate_out=args.rate_out, realtime=not args.no_realtime)
    robot = UttgServo(
        UttgServoConfig(
            inner=FakeBusRobotConfig(log_path=str(log_path), camera_size=camera, calibration_dir=tmp),
            robot_model="franka",
            generator=generator,
            rate_in=args.rate_in,
            calibration_dir=tmp,
        )
    )
    keys = list(robot.action_features)
    n = int((args.seconds + 1.0) * args.rate_in)
    actions = policy_actions(np.asarray(model.home_action, dtype=float), arm, n, args.rate_in, args.chunk, seed=0)
    teleop = ChunkPlayer(ChunkPlayerConfig(calibration_dir=tmp), keys, actions)
    sent: list[tuple[float, np.ndarray]] = []
    send = robot.send_action

    def timed_send(action: dict[str, Any]) -> dict[str, Any]:
        sent.append((time.perf_counter(), np.array([action[k] for k in keys])))
        return send(action)

    robot.send_action = timed_send  # type: ignore[method-assign]
    load_before = os.getloadavg()
    robot.connect()
    try:
        processors = make_default_processors()
        with contextlib.redirect_stdout(io.StringIO()):  # its per-iteration loop-time lines
            teleop_loop(teleop, robot, args.rate_in, *processors, duration=args.seconds)
        stats = robot.servo_stats()
    finally:
        robot.disconnect()
    load_after = os.getloadavg()

    writes = np.load(log_path)
    w_t, w_q = writes["t"], writes["goal"]
    ref_t = np.array([s[0] for s in sent])
    ref_q = np.array([s[1] for s in sent])
    dt = 1.0 / args.rate_out
    lateness_ms = 1e3 * stats["lateness_s"][int(SKIP_S * args.rate_out) :]
    span = w_t[-1] - w_t[0]
    report: dict[str, Any] = {
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "cpus": os.cpu_count(),
        "load_avg_before": load_before,
        "load_avg_after": load_after,
        "seconds": float(span),
        "rate_out_hz": args.rate_out,
        "rate_in_hz": args.rate_in,
        "loop_hz_measured": float((len(ref_t) - 1) / (ref_t[-1] - ref_t[0])),
        "camera": args.camera,
        "method": generator.method_spec(),
        "writes": int(len(w_t)),
        "write_rate_hz": float((len(w_t) - 1) / span),
        "lateness_ms": {
            "p50": float(np.percentile(lateness_ms, 50)),
            "p99": float(np.percentile(lateness_ms, 99)),
            "p999": float(np.percentile(lateness_ms, 99.9)),
            "max": float(lateness_ms.max()),
        },
        "counters": stats["counters"],
        "realtime": stats["realtime"],
    }
    report["uttg_servo"] = stream_metrics(w_t, w_q[:, arm], ref_t, ref_q[:, arm], dt)
    multiplier = args.rate_out / args.rate_in
    if abs(multiplier - round(multiplier)) < 1e-9:
        i_t, i_q = interpolator_stream(ref_t, ref_q, int(round(multiplier)), args.rate_out)
        base = stream_metrics(i_t, i_q[:, arm], ref_t, ref_q[:, arm], dt)
        ours = report["uttg_servo"]
        report["action_interpolator"] = base
        report["ratios"] = {"mav": ours["mav"] / base["mav"], "jerk_rms": ours["jerk_rms"] / base["jerk_rms"]}
        report["targets"] = {
            "mav<=0.5x": bool(report["ratios"]["mav"] <= 0.5),
            "jerk<=0.1x": bool(report["ratios"]["jerk_rms"] <= 0.1),
            "latency<=interp+10ms": bool(ours["latency_ms"] <= base["latency_ms"] + 10.0),
        }
    report.setdefault("targets", {})["lateness_p99<=1ms"] = bool(report["lateness_ms"]["p99"] <= 1.0)
    print(json.dumps(report, indent=2, default=float))
    if args.json:
        args.json.write_text(json.dumps(report, indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
