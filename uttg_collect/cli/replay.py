"""``uttg-replay``: re-execute a recorded episode in its simulation from the same initial scene.

    uttg-replay --root outputs/datasets/NAME --episode 3                     # recorded actions (dataset fps)
    uttg-replay --root DIR --episode 3 --source command                      # stored output-rate commands
    uttg-replay --root DIR --episode 3 --source input --method linear --rate-in 10 --video ep3_linear.mp4

Prints task success and the deviation from the recording (measured joints vs ``observation.state``);
``--json FILE`` (or ``-``) writes the full report. Exit code 0 on success of the replay itself, 2 for bad
arguments or a dataset lacking what the mode needs, 1 for an unreadable episode file.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path

logger = logging.getLogger("uttg_collect.replay")


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"--video-size must look like 640x480, got {text!r}") from err
    if width < 2 or height < 2:
        raise argparse.ArgumentTypeError(f"--video-size must be at least 2x2, got {text!r}")
    return width, height


def build_parser() -> argparse.ArgumentParser:
    from uttg_collect.cli.common import OneLineParser
    from uttg_collect.cli.common import rate as _positive

    parser = OneLineParser(
        prog="uttg-replay",
        description=__doc__.splitlines()[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="\n".join(__doc__.splitlines()[2:]),
    )
    parser.add_argument("--root", required=True, type=Path, help="dataset root written by uttg-record")
    parser.add_argument("--episode", type=int, default=0, help="episode index (default 0)")
    parser.add_argument(
        "--source",
        choices=("action", "command", "input"),
        default="action",
        help="action: dataset action column; command: stored output-rate stream; input: raw "
        "operator input re-run through --method/--rate-in (default action)",
    )
    parser.add_argument(
        "--method",
        help="input: method spec (zoh, linear, uttg-smooth, uttg-rapid:mu=0.3, ...); default the recorded one",
    )
    parser.add_argument("--rate-in", type=_positive, help="input: re-sample the operator input to this rate [Hz]")
    parser.add_argument("--rate-out", type=_positive, help="output (servo) rate [Hz]; default the recorded one")
    parser.add_argument(
        "--hold",
        action="store_true",
        help="action: hold each frame's action until the next (lerobot-replay) instead of "
        "interpolating linearly at the output rate",
    )
    parser.add_argument("--video", type=Path, help="write an MP4 of the replay (H.264, dataset fps)")
    parser.add_argument("--camera", help="camera for --video (default the first recorded camera)")
    parser.add_argument("--video-size", type=_size, help="WxH for --video (default the recorded image size)")
    parser.add_argument("--json", help="write the report as JSON to this file ('-' = stdout)")
    parser.add_argument(
        "--log-level",
        default="INFO",
        type=str.upper,
        choices=("DEBUG", "INFO", "WARNING", "ERROR"),
        help="log level (default INFO)",
    )
    return parser


def _print_summary(report) -> None:
    rec, rep = report.recorded, report.replayed
    if report.source == "action":
        what = f"recorded actions ({report.interpolation} to {report.rate_out:g} Hz)"
    elif report.source == "command":
        what = f"stored command stream ({report.rate_out:g} Hz)"
    else:
        what = f"operator input through {report.method} ({report.rate_in:g} Hz in, {report.rate_out:g} Hz out)"
    print(f"\nEpisode {report.episode} of {report.root} in {report.env}: {what}")
    print(
        f"  task success: recorded {rec.get('success')} (reward {rec.get('max_reward')}), "
        f"replayed {rep['success']} (reward {rep['max_reward']:g}); {rep['frames']} frames, {rep['reason']}"
    )
    for label, dev in (
        ("measured state vs observation.state", report.state_deviation),
        ("command vs recorded action", report.action_deviation),
    ):
        if "rms_arm" in dev:
            print(
                f"  {label}: arm RMS {1e3 * dev['rms_arm']:.2f} mrad, max {1e3 * dev['max_arm']:.2f} mrad "
                f"({dev['worst_arm_joint']}), over {dev['frames_compared']} frames"
            )
    if report.source == "input" and report.command_metrics:
        new, old = report.command_metrics, report.recorded_metrics
        for key, unit in (("mav", "rad/s²"), ("jerk_rms", "rad/s³"), ("latency_ms", "ms")):
            if new.get(key) is not None:
                before = old.get(key)
                print(f"  {key}: {new[key]:.3g} {unit}" + (f" (recorded {before:.3g})" if before is not None else ""))
    if report.video:
        print(f"  video: {report.video}")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("uttg_collect").setLevel(args.log_level.upper())
    os.environ.setdefault("HF_HUB_OFFLINE", "1")  # a local root: never ask the Hub

    from uttg_collect.cli.common import fail
    from uttg_collect.envs.errors import EnvError
    from uttg_collect.kinematics.errors import KinematicsError
    from uttg_collect.methods import UnknownMethodError
    from uttg_collect.pipeline.rig import RigError
    from uttg_collect.replay.dataset import RecordedDataset
    from uttg_collect.replay.errors import EpisodeReadError, ReplayError
    from uttg_collect.replay.jsonable import dumps
    from uttg_collect.replay.replay_episode import ReplayOptions, replay_episode
    from uttg_collect.sources.base import SourceError

    options = ReplayOptions(
        source=args.source,
        method=args.method,
        rate_in=args.rate_in,
        rate_out=args.rate_out,
        interpolate=not args.hold,
        video=args.video,
        camera=args.camera,
        video_size=args.video_size,
    )
    if args.source != "input" and (args.method or args.rate_in):
        return fail("uttg-replay", "--method and --rate-in apply to --source input only")
    if args.episode < 0:
        return fail("uttg-replay", f"--episode must be >= 0, got {args.episode}")
    try:
        dataset = RecordedDataset(args.root)
        report = replay_episode(dataset, args.episode, options)
    except EpisodeReadError as err:
        logger.error("%s", err)
        return 1
    except (ReplayError, UnknownMethodError, RigError, SourceError, EnvError, KinematicsError, ValueError) as err:
        return fail("uttg-replay", err)
    if args.json:
        text = dumps(report.to_dict())
        if args.json == "-":
            print(text)
            return 0
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(text, encoding="utf-8")
    _print_summary(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
