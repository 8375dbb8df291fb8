"""``uttg-evaluate dataset``: quality report of a recorded dataset, outlier flags, optional filtered copy.

    uttg-evaluate dataset --root outputs/datasets/NAME --out reports/NAME
    uttg-evaluate dataset --root DIR --out reports/NAME --drop-flagged outputs/datasets/NAME_clean
    uttg-evaluate dataset --root DIR --out reports/NAME --workers 2          # 2 processes (datatrove)
    uttg-evaluate dataset --root DIR --out reports/NAME --executor slurm --slurm-partition cpu --tasks 32

Writes ``report.md``, ``report.json`` and PNGs into ``--out``. Exit code 0 when every episode was readable,
1 when some were not (the report still covers the others), 2 for a root that is not a dataset or bad flags.
"""

from __future__ import annotations

import argparse
import logging
import os
from pathlib import Path

logger = logging.getLogger("uttg_collect.evaluate.dataset")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    doc = __doc__ or ""
    parser = subparsers.add_parser(
        "dataset",
        help=doc.splitlines()[0].split(": ", 1)[-1].rstrip("."),
        description=doc,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--root", required=True, type=Path, help="dataset root written by uttg-record")
    parser.add_argument("--out", required=True, type=Path, help="directory for report.md, report.json and PNGs")
    parser.add_argument(
        "--drop-flagged",
        type=Path,
        metavar="OUT_ROOT",
        help="write a copy of the dataset without the flagged episodes here (LeRobot delete_episodes)",
    )
    parser.add_argument(
        "--z-threshold",
        type=float,
        default=3.5,
        help="robust z-score above which MAV / jerk RMS flags an episode (default 3.5)",
    )
    parser.add_argument("--keep-failed", action="store_true", help="do not flag episodes that failed the task")
    parser.add_argument("--skip-video-check", action="store_true", help="do not decode the videos")
    engine = parser.add_argument_group("sharding (datatrove; see docs/rerecord.md)")
    engine.add_argument(
        "--workers", type=int, default=None, help="tasks at the same time (default 1: no sharding; slurm: no limit)"
    )
    engine.add_argument("--tasks", type=int, default=None, help="shards of episodes (default: --workers)")
    engine.add_argument("--executor", choices=("local", "slurm"), default="local", help="local processes or SLURM")
    engine.add_argument("--slurm-partition", default=None, help="SLURM partition (--executor slurm)")
    engine.add_argument("--slurm-time", default="02:00:00", help="SLURM time limit per task")
    parser.add_argument(
        "--progress", action=argparse.BooleanOptionalAction, default=True, help="progress bar (only on a terminal)"
    )
    parser.set_defaults(run=run)
    return parser


def run(args: argparse.Namespace) -> int:
    os.environ.setdefault("HF_HUB_OFFLINE", "1")  # a local root: never ask the Hub

    import math
    import sys

    from uttg_collect.cli.common import fail
    from uttg_collect.distributed.executors import SubmitError
    from uttg_collect.errors import ConfigError
    from uttg_collect.replay.dataset import RecordedDataset
    from uttg_collect.replay.dataset_report import evaluate_dataset
    from uttg_collect.replay.errors import ReplayError
    from uttg_collect.replay.filtered_copy import FilteredCopyError, write_filtered_copy
    from uttg_collect.replay.outliers import FlagRules
    from uttg_collect.replay.report_files import write_report
    from uttg_collect.settings.engine import EngineSettings, SlurmSettings

    if not (math.isfinite(args.z_threshold) and args.z_threshold > 0):
        return fail("uttg-evaluate dataset", f"--z-threshold must be a number > 0, got {args.z_threshold}")
    rules = FlagRules(z_threshold=args.z_threshold, flag_failed=not args.keep_failed)
    try:
        engine = EngineSettings(
            executor=args.executor,
            workers=args.workers,
            tasks=args.tasks,
            slurm=SlurmSettings(partition=args.slurm_partition, time=args.slurm_time, job_name="uttg-evaluate"),
        )
    except ConfigError as err:
        return fail(
            "uttg-evaluate dataset", str(err).replace("--engine.", "--").replace("slurm.partition", "slurm-partition")
        )
    progress = args.progress and sys.stderr.isatty()
    try:
        dataset = RecordedDataset(args.root)
        if engine.parallel == 1 and args.tasks is None and args.executor == "local":
            report = evaluate_dataset(dataset, rules, check_videos=not args.skip_video_check, progress=progress)
        else:
            from uttg_collect.replay.sharded_report import evaluate_dataset_sharded

            sharded = evaluate_dataset_sharded(
                dataset, rules, engine, args.out / "shards", not args.skip_video_check, progress
            )
            if sharded is None:
                print(f"Submitted to SLURM (logs in {args.out / 'shards'}); run the same command again for the report")
                return 0
            report = sharded
    except (ReplayError, SubmitError) as err:
        return fail("uttg-evaluate dataset", err)
    drop_hint = None
    if report.flags and not args.drop_flagged:
        filtered = args.root.with_name(args.root.name + "_filtered")
        drop_hint = f"uttg-evaluate dataset --root {args.root} --out {args.out} --drop-flagged {filtered}" + (
            " --keep-failed" if args.keep_failed else ""
        )
    files = write_report(report, dataset, args.out, drop_hint)
    summary = report.summary()
    print(
        f"\n{summary['episodes']} episode(s) evaluated, {summary['readable']} readable, "
        f"{summary['successes']} successful, {summary['flagged']} flagged"
    )
    for index, reasons in sorted(report.flags.items()):
        print(f"  episode {index}: {'; '.join(reasons)}")
    print(f"Report: {files[1]} (+ {', '.join(p.name for p in files if p.suffix == '.png')}, report.json)")
    code = 0 if summary["readable"] == summary["episodes"] else 1
    if args.drop_flagged:
        try:
            copy = write_filtered_copy(dataset, report.flagged, args.drop_flagged)
        except FilteredCopyError as err:
            logger.error("%s", err)
            return 2
        print(
            f"Filtered copy: {copy.root} ({len(copy.episode_map)} episode(s), {copy.frames} frames; dropped "
            f"{copy.dropped}); it loads with LeRobotDataset(..., root={str(copy.root)!r}, video_backend='pyav')"
        )
    return code
