"""``uttg-evaluate success``: replay human recordings through methods at a reduced input rate, score task success.

    uttg-evaluate success --input ../shared/data/aloha_transfer_cube_human_dev.npz --task aloha_transfer_cube \\
        --rate-in 10 --rate-out 200 --methods replay,zoh,linear,uttg-smooth,uttg-fast,uttg-rapid+kf [--json -]

Physics only unless ``--video DIR`` asks for one MP4 per method and episode.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Any

from uttg_collect.cli.common import rate

logger = logging.getLogger(__name__)

DEFAULT_METHODS = "replay,zoh,linear,uttg-smooth,uttg-fast,uttg-rapid+kf"
TASK_NAMES = ("aloha_transfer_cube", "aloha_insertion", "franka_pick_cube")  # = evaluation.success.TASKS


def _int_list(text: str) -> list[int]:
    out: list[int] = []
    try:
        for part in text.split(","):
            if "-" in part.strip()[1:]:
                lo, hi = part.split("-", 1)
                out.extend(range(int(lo), int(hi) + 1))
            elif part.strip():
                out.append(int(part))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected episode ids such as 0,3 or 0-9, got {text!r}") from None
    return out


def _float_list(text: str) -> list[float]:
    values = [rate(x) for x in text.split(",") if x.strip()]
    if not values:
        raise argparse.ArgumentTypeError(f"expected one or more rates in Hz > 0, got {text!r}")
    return values


def _size(text: str) -> tuple[int, int]:
    width, _, height = text.lower().partition("x")
    try:
        size = int(width), int(height)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 640x480, got {text!r}") from None
    if min(size) < 2:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT of at least 2x2, got {text!r}")
    return size


def _dry_run(task: str, methods: list[str], rates_in: list[float], rate_out: float) -> None:
    """Every method planned once with the task robot's limits (a bad parameter is refused before any episode)."""
    from uttg_collect.cli.common import dry_run_method
    from uttg_collect.evaluation.success import TASKS
    from uttg_collect.kinematics.errors import KinematicsError
    from uttg_collect.kinematics.robot_config import load_robot

    try:
        robot = load_robot(TASKS[task][1])
    except KinematicsError:
        return  # the benchmark falls back to the env's ranges; it reports bad methods itself
    for method in methods:
        for rate_in in rates_in:
            dry_run_method(method, robot.action_limits(), rate_in, rate_out, robot.actuator_groups, robot.home_action)


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "success",
        help="task success of human recordings replayed through each method at a reduced input rate",
        description=__doc__.splitlines()[0],
    )
    parser.add_argument("--input", required=True, type=Path, help="recordings .npz (action, episode_index, ...)")
    parser.add_argument("--task", required=True, choices=TASK_NAMES, help="simulated task to score")
    parser.add_argument("--rate-in", type=_float_list, default=[10.0], help="input rate(s) in Hz, e.g. 10 or 10,5")
    parser.add_argument("--rate-out", type=rate, default=200.0, help="command (output) rate in Hz, >= every --rate-in")
    parser.add_argument("--methods", default=DEFAULT_METHODS, help=f"comma-separated (default {DEFAULT_METHODS})")
    parser.add_argument("--episodes", type=_int_list, default=None, help="episode ids, e.g. 0,3 or 0-9 (default all)")
    parser.add_argument("--json", dest="json_out", default=None, help="write JSON results to PATH, or - for stdout")
    parser.add_argument("--video", type=Path, default=None, help="directory for one MP4 per method and episode")
    parser.add_argument("--video-camera", default=None, help="camera for --video (default: top / front)")
    parser.add_argument("--video-size", type=_size, default=(640, 480), help="WIDTHxHEIGHT for --video")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(run=run)
    return parser


def run(args: argparse.Namespace) -> int:
    from uttg_collect.cli.common import fail
    from uttg_collect.cli.record_args import check_npz
    from uttg_collect.errors import ConfigError
    from uttg_collect.evaluation.stream import check_rates
    from uttg_collect.evaluation.success import (
        SuccessBenchmark,
        format_table,
        load_recordings,
        report_dict,
    )
    from uttg_collect.methods import UnknownMethodError, parse_method

    prog = "uttg-evaluate success"
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    try:
        if not methods:
            raise ConfigError("--methods is empty; give a comma-separated list such as replay,zoh,uttg-smooth")
        for rate_in in args.rate_in:
            check_rates(rate_in, args.rate_out)
        for m in methods:
            if m != "replay":
                parse_method(m)
        check_npz("--input", args.input)
        _dry_run(args.task, [m for m in methods if m != "replay"], args.rate_in, args.rate_out)
        recordings = load_recordings(args.input, args.episodes)
    except (ConfigError, UnknownMethodError, FileNotFoundError, ValueError, KeyError) as err:
        return fail(prog, err)
    bench = SuccessBenchmark(
        task=args.task,
        recordings=recordings,
        methods=methods,
        rate_out=args.rate_out,
        video_dir=args.video,
        video_camera=args.video_camera,
        video_size=args.video_size,
        progress=not args.no_progress and sys.stderr.isatty(),
    )
    reports: list[dict[str, Any]] = []
    try:
        for rate_in in args.rate_in:
            summaries = bench.run(rate_in)
            reports.append(report_dict(rate_in, args.rate_out, summaries))
            if args.json_out != "-":
                print(format_table(rate_in, args.rate_out, summaries), end="\n\n")
    except (UnknownMethodError, ConfigError) as err:  # a method parameter out of range (e.g. mu=7)
        return fail(prog, err)
    finally:
        bench.close()
    if args.json_out is not None:
        payload = reports[0] if len(reports) == 1 else {"rate_out": args.rate_out, "runs": reports}
        text = json.dumps(payload, indent=2)
        if args.json_out == "-":
            sys.stdout.write(text + "\n")
        else:
            Path(args.json_out).write_text(text + "\n")
    return 0
