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

logger = logging.getLogger(__name__)

DEFAULT_METHODS = "replay,zoh,linear,uttg-smooth,uttg-fast,uttg-rapid+kf"
TASK_NAMES = ("aloha_transfer_cube", "aloha_insertion", "franka_pick_cube")  # = evaluation.success.TASKS


def _int_list(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        if "-" in part.strip()[1:]:
            lo, hi = part.split("-", 1)
            out.extend(range(int(lo), int(hi) + 1))
        elif part.strip():
            out.append(int(part))
    return out


def _float_list(text: str) -> list[float]:
    values = [float(x) for x in text.split(",") if x.strip()]
    if not values or any(v <= 0 for v in values):
        raise argparse.ArgumentTypeError(f"rates must be positive numbers, got {text!r}")
    return values


def _size(text: str) -> tuple[int, int]:
    width, _, height = text.lower().partition("x")
    return int(width), int(height)


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "success",
        help="task success of human recordings replayed through each method at a reduced input rate",
        description=__doc__.splitlines()[0],
    )
    parser.add_argument("--input", required=True, type=Path, help="recordings .npz (action, episode_index, ...)")
    parser.add_argument("--task", required=True, choices=TASK_NAMES, help="simulated task to score")
    parser.add_argument("--rate-in", type=_float_list, default=[10.0], help="input rate(s) in Hz, e.g. 10 or 10,5")
    parser.add_argument("--rate-out", type=float, default=200.0, help="command (output) rate in Hz")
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
    from uttg_collect.evaluation.success import (
        SuccessBenchmark,
        format_table,
        load_recordings,
        report_dict,
    )

    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    if not methods:
        logger.error("--methods is empty")
        return 2
    try:
        recordings = load_recordings(args.input, args.episodes)
    except (FileNotFoundError, ValueError) as err:
        logger.error("%s", err)
        return 2
    bench = SuccessBenchmark(
        task=args.task,
        recordings=recordings,
        methods=methods,
        rate_out=args.rate_out,
        video_dir=args.video,
        video_camera=args.video_camera,
        video_size=args.video_size,
        progress=not args.no_progress,
    )
    reports: list[dict[str, Any]] = []
    try:
        for rate_in in args.rate_in:
            summaries = bench.run(rate_in)
            reports.append(report_dict(rate_in, args.rate_out, summaries))
            if args.json_out != "-":
                print(format_table(rate_in, args.rate_out, summaries), end="\n\n")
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
