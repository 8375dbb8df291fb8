"""``uttg-evaluate stream``: score up-conversion methods on a recorded operator stream."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from uttg_collect.cli.common import non_negative, rate

if TYPE_CHECKING:
    pass

log = logging.getLogger(__name__)

DEFAULT_METHODS = "zoh,linear,ruckig,uttg-precise,uttg-rapid,uttg-precise+kf,uttg-rapid+kf,uttg-smooth,uttg-fast"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("stream", help="re-sample a recorded stream, run methods, print metrics")
    p.add_argument(
        "--input",
        required=True,
        type=Path,
        help=".npz with timestamp (N,) and action (N, J) joint targets, or pose (N, [2,] 4, 4) "
        "[+ gripper (N, [2])] end-effector targets solved through IK; optional episode_index",
    )
    p.add_argument("--robot", default="aloha", help="robot name (aloha, franka) or parameter file path")
    p.add_argument(
        "--condition",
        default="clean",
        help="input condition: clean, leader-usb (joints), phone-wifi, vr-wifi, vision-hand (poses "
        "through IK); the flags below override its numbers (docs/benchmarks.md)",
    )
    p.add_argument(
        "--rate-in",
        type=rate,
        default=None,
        help="input rate the methods see [Hz]; default the condition's device rate, else 25; joint "
        "conditions at most the recording's own rate",
    )
    p.add_argument("--rate-out", type=rate, default=200.0, help="output (servo) rate [Hz]; >= --rate-in")
    p.add_argument("--input-rate", type=rate, default=None, help="native rate when the file has no timestamp")
    p.add_argument("--methods", default=DEFAULT_METHODS, help="comma-separated; parameters as name:key=value")
    p.add_argument("--episodes", default=None, help="comma-separated episode positions (0-based), default all")
    p.add_argument(
        "--delay-ms",
        type=non_negative,
        default=None,
        help="constant delay from sample to method [ms]; replaces the condition's (clean: 0)",
    )
    p.add_argument(
        "--jitter-ms",
        type=non_negative,
        default=0.0,
        help="clean only: uniform arrival jitter (+-) added to every input [ms]",
    )
    p.add_argument(
        "--jitter", default=None, help="random extra delay: none | uniform:ms=W | lognormal:median=M:p99=P [ms]"
    )
    p.add_argument("--loss", default=None, help="Gilbert-Elliott loss: RATE or RATE:MEAN_BURST (messages), e.g. 0.01:4")
    p.add_argument(
        "--stamps",
        choices=("sender", "arrival"),
        default=None,
        help="time stamps the method gets: the device's (sender) or the reader's clock on receipt",
    )
    p.add_argument(
        "--noise-mrad", type=non_negative, default=None, help="joint conditions: Gaussian noise per arm joint"
    )
    p.add_argument("--noise-mm", type=non_negative, default=None, help="pose conditions: Gaussian noise per axis [mm]")
    p.add_argument(
        "--noise-deg", type=non_negative, default=None, help="pose conditions: rotation noise per axis [deg]"
    )
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed of the condition's random draws (default 0; clean's --jitter-ms keeps its per-episode seed)",
    )
    p.add_argument("--json", default=None, help="write the JSON result to this file ('-' = stdout)")
    p.add_argument("--plot", type=Path, default=None, help="PNG: reference, input and outputs for one joint")
    p.add_argument("--plot-joint", type=int, default=1, help="joint index for --plot")
    p.add_argument("--dump", type=Path, default=None, help="write raw outputs (.npz) to recompute every figure")
    p.set_defaults(run=run)


def _parse_episodes(text: str | None) -> list[int] | None:
    if text is None:
        return None
    try:
        return [int(x) for x in text.split(",") if x.strip()]
    except ValueError as err:
        from uttg_collect.errors import ConfigError

        raise ConfigError(f"--episodes must be comma-separated integers, got {text!r}") from err


def _table(results: dict, rate_in: float, rate_out: float) -> str:
    head = f"{'method':34s} {'MAV':>8s} {'jerk RMS':>10s} {'latency':>8s} {'error':>8s} {'max err':>8s} {'viol':>6s} {'plan p99':>9s}"
    units = f"{'':34s} {'rad/s²':>8s} {'rad/s³':>10s} {'ms':>8s} {'mrad':>8s} {'mrad':>8s} {'':>6s} {'ms':>9s}"
    lines = [f"input {rate_in:g} Hz -> output {rate_out:g} Hz", head, units]
    for name, r in results.items():
        lines.append(
            f"{name:34s} {r['mav']:8.3f} {r['jerk_rms']:10.0f} {r['latency_ms']:8.1f} "
            f"{1000 * r['tracking_error']:8.2f} {1000 * r['max_error']:8.1f} {r['limit_violations']:6d} {r['plan_ms_p99']:9.3f}"
        )
    return "\n".join(lines)


def _native_rate(episodes: list) -> float:
    """The recording's own sample rate [Hz] (median over all episodes' stamp steps)."""
    steps = np.concatenate([np.diff(np.asarray(ep.times, dtype=float)) for ep in episodes])
    steps = steps[np.isfinite(steps) & (steps > 0)]
    return float(1.0 / np.median(steps)) if steps.size else float("inf")


def _condition(args: argparse.Namespace):
    """The condition named by ``--condition`` with every explicit flag applied (``ConditionError`` if they clash)."""
    from uttg_collect.evaluation.conditions import ConditionError, parse_loss, resolve_condition
    from uttg_collect.evaluation.conditions.network import parse_jitter

    overrides: dict = {
        "noise_mrad": args.noise_mrad,
        "noise_mm": args.noise_mm,
        "noise_deg": args.noise_deg,
        "stamps": args.stamps,
        "seed": args.seed,
        "delay_s": None if args.delay_ms is None else args.delay_ms / 1000.0,
    }
    if args.jitter is not None:
        try:
            overrides["jitter"] = parse_jitter(args.jitter)
        except ValueError as err:
            raise ConditionError(f"--jitter: {err}") from None
    if args.loss is not None:
        overrides["loss"], overrides["loss_burst"] = parse_loss(args.loss)
    cond = resolve_condition(args.condition, **overrides)
    if args.jitter_ms and not cond.is_clean:
        raise ConditionError(
            f"--jitter-ms is the clean stream's uniform +-jitter; with --condition {args.condition} "
            "or other condition flags give --jitter uniform:ms=W or --jitter lognormal:median=M:p99=P"
        )
    return cond


def _condition_record(cond) -> dict:
    import dataclasses

    record = dataclasses.asdict(cond)
    record["jitter"] = cond.jitter.describe()
    return record


def run(args: argparse.Namespace) -> int:
    from uttg_collect.cli.common import dry_run_method, fail
    from uttg_collect.cli.record_args import check_npz
    from uttg_collect.errors import ConfigError
    from uttg_collect.evaluation.conditions.prepare import prepare
    from uttg_collect.evaluation.pose_inputs import is_pose_file, load_pose_stream
    from uttg_collect.evaluation.recording import RecordingError, load_joint_stream, select_episodes
    from uttg_collect.evaluation.stream import benchmark, check_rates
    from uttg_collect.kinematics.errors import KinematicsError
    from uttg_collect.kinematics.robot_config import load_robot
    from uttg_collect.methods import UnknownMethodError, parse_method

    prog = "uttg-evaluate stream"
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    inputs, truths, ik_summary = None, None, {}
    try:
        cond = _condition(args)
        rate_in = args.rate_in or cond.rate or 25.0
        delay_s = cond.delay_s if cond.is_clean else 0.0  # other conditions carry their delay in the stream
        if not methods:
            raise ConfigError("--methods is empty; give a comma-separated list such as zoh,linear,uttg-smooth")
        check_rates(rate_in, args.rate_out, delay_s, args.jitter_ms / 1000.0)
        for m in methods:
            parse_method(m)
        robot = load_robot(args.robot)
        limits = robot.action_limits()
        for m in methods:  # every parameter checked (e.g. mu in (0, 1)) before any work or output
            dry_run_method(m, limits, rate_in, args.rate_out, robot.actuator_groups, robot.home_action)
        check_npz("--input", args.input)
        wanted = _parse_episodes(args.episodes)
        pose_file = is_pose_file(args.input)
        loaded = (
            load_pose_stream(args.input, args.input_rate)
            if pose_file
            else load_joint_stream(args.input, args.input_rate)
        )
        native = _native_rate(loaded)
        if cond.space == "joint" and rate_in > native * 1.001:
            raise ConfigError(
                f"--rate-in {rate_in:g} Hz is above the recording's own rate ({native:.4g} Hz); "
                f"give at most {native:.4g}"
            )
        prepared = prepare(robot, select_episodes(loaded, wanted), pose_file, cond, rate_in)
        episodes, inputs, truths, ik_summary = prepared.episodes, prepared.inputs, prepared.truths, prepared.summary
    except (UnknownMethodError, RecordingError, KinematicsError, ConfigError) as err:
        return fail(prog, err)
    except (ValueError, KeyError, OSError) as err:  # a file whose arrays do not fit the layout
        return fail(prog, f"--input {args.input}: {type(err).__name__}: {err}")
    if episodes[0].values.shape[1] != robot.action_dim:
        print(
            f"uttg-evaluate stream: {args.input} has {episodes[0].values.shape[1]}-D actions but robot "
            f"{robot.name!r} takes {robot.action_dim} ({', '.join(robot.action_names)})",
            file=sys.stderr,
        )
        return 2
    joints = np.asarray(robot.arm_indices)
    bench = benchmark(
        episodes,
        methods,
        rate_in,
        args.rate_out,
        limits,
        joints,
        delay_s,
        args.jitter_ms / 1000.0,
        progress=sys.stderr.isatty(),
        groups=robot.actuator_groups,
        inputs=inputs,
        truths=truths,
    )
    for result in bench.results.values():
        result.update(ik_summary)
    record = {
        "rate_in": rate_in,
        "rate_out": args.rate_out,
        "robot": robot.name,
        "delay_ms": 1000.0 * cond.delay_s,
        "jitter_ms": args.jitter_ms,
        "condition": _condition_record(cond),
        "joints": [robot.action_names[i] for i in joints],
        "results": bench.results,
    }
    if args.json == "-":
        print(json.dumps(record, indent=2))
    else:
        print(_table(bench.results, rate_in, args.rate_out))
        if args.json:
            Path(args.json).write_text(json.dumps(record, indent=2))
    if args.dump:
        arrays: dict[str, np.ndarray] = {}
        for (method, index), out in bench.outputs.items():
            arrays[f"out_t__{method}__{index}"] = out.times
            arrays[f"out_q__{method}__{index}"] = out.positions
        for ep in episodes:
            arrays[f"ref_t__{ep.index}"] = ep.times
            arrays[f"ref_q__{ep.index}"] = ep.values
            arrays[f"in_t__{ep.index}"] = bench.inputs[ep.index].stamps
            arrays[f"in_q__{ep.index}"] = bench.inputs[ep.index].values
        np.savez_compressed(args.dump, allow_pickle=False, **arrays)  # numbers only
        log.info("raw outputs written to %s", args.dump)
    if args.plot:
        from uttg_collect.evaluation.plots import plot_stream

        ep = episodes[0]
        outs = {m: (bench.outputs[(m, ep.index)].times, bench.outputs[(m, ep.index)].positions) for m in methods}
        inp = bench.inputs[ep.index]
        plot_stream(
            args.plot,
            ep.times,
            ep.values,
            inp.stamps,
            inp.values,
            outs,
            args.plot_joint,
            robot.action_names[args.plot_joint],
        )
        log.info("plot written to %s", args.plot)
    return 0
