"""``uttg-rerecord``: re-record every episode of a dataset or stream through the pipeline, sharded by episode.

    uttg-rerecord --input.path recordings.npz --dataset.root outputs/datasets/re --engine.workers 2
    uttg-rerecord --input.repo_id lerobot/aloha_sim_transfer_cube_human --generator.mode precise --no-video
    uttg-rerecord --input.root DIR --engine.executor slurm --engine.slurm.partition cpu --engine.tasks 64

Each source episode's operator input (the UTTG record's raw input, or the ``action`` column at the dataset's
fps, or the .npz stream) goes through IK (pose input, or ``--input.source_robot``'s FK) -> predictor ->
generator -> the target simulation on the simulated clock, recorded exactly as ``uttg-record`` records. The
episodes are split into ``--engine.tasks`` shards run by datatrove (``--engine.workers`` processes here, or a
SLURM job array), merged with LeRobot's ``aggregate_datasets`` into ``--dataset.root``; scene seed = ``--sim.seed``
+ source episode index, so the result does not depend on the sharding. ``--no-video`` = ``--dataset.video false``.

A re-run of the same command resumes: finished shards are skipped. Exit 0 when every episode was re-recorded
(episodes that failed the task are flagged, listed, kept), 1 when some could not be, 2 for bad input.
See docs/rerecord.md.
"""

from __future__ import annotations

import logging
import sys

logger = logging.getLogger("uttg_collect.rerecord")

PROG = "uttg-rerecord"


def parse_config(argv: list[str]):
    """The :class:`RerecordConfig` of ``argv``; :class:`ConfigError` (one line) for anything unusable."""
    import argparse
    import contextlib
    import io

    import draccus

    from uttg_collect.cli.record_args import draccus_message
    from uttg_collect.cli.rerecord_config import RerecordConfig
    from uttg_collect.errors import ConfigError

    args = ["--dataset.video=false" if a == "--no-video" else a for a in argv]
    errors = io.StringIO()
    try:
        with contextlib.redirect_stderr(errors):
            return draccus.parse(config_class=RerecordConfig, args=args, exit_on_error=False)
    except SystemExit as err:
        if err.code == 0:
            raise
        lines = [line for line in errors.getvalue().splitlines() if line.strip()]
        message = lines[-1].split("error: ", 1)[-1] if lines else f"invalid arguments (exit {err.code})"
        raise ConfigError(draccus_message(Exception(message)).replace("uttg-record", PROG)) from None
    except (draccus.utils.DraccusException, argparse.ArgumentError) as err:
        raise ConfigError(draccus_message(err, args).replace("uttg-record", PROG)) from None
    except (ValueError, TypeError, AttributeError, KeyError) as err:
        raise ConfigError(f"invalid configuration: {' '.join(str(err).split())}") from None


def _check_input(cfg, reader, episodes: tuple[int, ...]) -> None:
    """The first readable episode fits the target robot (a joint width mismatch fails every episode)."""
    from uttg_collect.errors import ConfigError
    from uttg_collect.kinematics import load_robot
    from uttg_collect.rerecord.errors import SourceEpisodeError

    target = load_robot(cfg.robot)
    if cfg.input.source_robot:
        source = load_robot(cfg.input.source_robot)  # a KinematicsError (exit 2) for an unknown robot
        if len(source.end_effectors) != len(target.end_effectors):
            raise ConfigError(
                f"--input.source_robot {cfg.input.source_robot} has {len(source.end_effectors)} end effector(s), "
                f"--robot {cfg.robot} has {len(target.end_effectors)}: its TCP poses cannot drive the target's IK"
            )
        return
    width = len(target.action_names)
    for index in episodes:
        try:
            rows = reader.read(index).rows
        except SourceEpisodeError:
            continue
        if rows.q is not None and rows.q.shape[1] != width:
            raise ConfigError(
                f"the input's joint samples have {rows.q.shape[1]} values, --robot {cfg.robot} has {width} "
                "actions; pass --input.source_robot NAME to retarget them through FK and IK"
            )
        return


def run(cfg) -> int:
    from uttg_collect.cli.common import fail
    from uttg_collect.cli.rerecord_config import resolve
    from uttg_collect.distributed.executors import SubmitError
    from uttg_collect.errors import ConfigError
    from uttg_collect.kinematics.errors import KinematicsError
    from uttg_collect.rerecord.engine import rerecord, warm_up
    from uttg_collect.rerecord.errors import MergeError, RerecordInputError
    from uttg_collect.rerecord.inputs import open_input
    from uttg_collect.rerecord.plan import InputSpec

    warm_up(cfg.engine, len(cfg.input.episodes or ()) or 2)  # its imports overlap reading the input
    inp = cfg.input
    try:
        reader = open_input(InputSpec(inp.path, inp.repo_id, inp.root, inp.rate_hz, inp.source_robot))
        plan = resolve(cfg, len(reader))
        _check_input(cfg, reader, plan.episodes)
    except (ConfigError, RerecordInputError, KinematicsError) as err:
        return fail(PROG, err)
    logger.info(
        "re-recording %d episode(s) of %s into %s: %d task(s) on the %s executor, %d worker(s)",
        len(plan.episodes),
        reader.describe(),
        plan.root,
        plan.tasks,
        cfg.engine.executor,
        cfg.engine.parallel,
    )
    try:
        result = rerecord(plan, cfg.engine, progress=cfg.progress and sys.stderr.isatty())
    except (RerecordInputError, SubmitError) as err:
        return fail(PROG, err)
    except MergeError as err:
        logger.error("%s", err)
        return 1
    if result.submitted:
        print(
            f"Submitted {plan.tasks} task(s) and the merge to SLURM; logs in {plan.work_dir}/datatrove. "
            f"The merged dataset will be {plan.root}; run the same command again for the summary."
        )
        return 0
    from uttg_collect.rerecord.summary import print_summary

    return print_summary(plan, result)


def main(argv: list[str] | None = None) -> int:
    from uttg_collect.cli.common import fail
    from uttg_collect.errors import ConfigError

    argv = sys.argv[1:] if argv is None else argv
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        cfg = parse_config(argv)
    except ConfigError as err:
        return fail(PROG, err)
    level = str(cfg.log_level).upper()
    if level not in ("DEBUG", "INFO", "WARNING", "ERROR", "CRITICAL"):
        return fail(PROG, f"--log_level must be DEBUG, INFO, WARNING or ERROR, got {cfg.log_level!r}")
    logging.getLogger("uttg_collect").setLevel(level)
    return run(cfg)


if __name__ == "__main__":
    sys.exit(main())
