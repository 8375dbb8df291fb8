"""``uttg-record``: teleoperate a simulated ALOHA or Franka through UTTG and record a LeRobot v3 dataset.

    uttg-record                                   # ALOHA transfer cube, scripted operator, 3 episodes
    uttg-record --config configs/record_franka.yaml --dataset.num_episodes 10
    uttg-record --source.type replay --source.path recordings.npz --generator.mode precise
    uttg-record --source.type pose_stream --source.port 5005 --clock wall
    uttg-record --resume true --dataset.root outputs/datasets/NAME

Flags follow LeRobot's draccus convention (``--dataset.repo_id local/x``, ``--source.teleop.type so101_leader``);
``--config FILE.yaml`` loads a preset, flags override it. See ``configs/record_*.yaml`` for every option.

Episode start: input that arrives before an episode starts (between episodes, or while the scene resets) is
discarded, with one log line giving the count; start the sender (e.g. ``scripts/send_pose_stream.py``) when
the episode's log line appears, or keep it running. An episode that received no valid input is reported with a
warning and not saved (``--dataset.save_empty true`` keeps it); 3 such episodes in a row end the session.

Ctrl-C / SIGTERM: discards the episode in progress, finalizes the dataset and prints the summary (exit 130); a
second Ctrl-C within 1 s counts as the same request, a later one aborts at once (saved episodes are kept).
"""

from __future__ import annotations

import logging
import os
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from uttg_collect.cli.record_config import Resolved
    from uttg_collect.dataset.writer import DatasetRecorder
    from uttg_collect.pipeline.recorder_process import RecorderProcess
    from uttg_collect.pipeline.rig import Rig
    from uttg_collect.pipeline.session import RecordingSession, SessionSummary

logger = logging.getLogger("uttg_collect.record")


def _load_plugins(argv: list[str]) -> list[str]:
    """LeRobot's plugin discovery: installed ``lerobot_teleoperator_*`` packages and ``--*discover_packages_path``."""
    from lerobot.configs.parser import filter_arg, load_plugin, parse_plugin_args
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    for arg, path in parse_plugin_args("discover_packages_path", argv).items():
        load_plugin(path)
        argv = filter_arg(arg, argv)
    return argv


def _register_teleoperators() -> None:
    """Import LeRobot's teleoperator configs so ``--source.teleop.type`` knows their names."""
    import importlib

    for name in (
        "so_leader",
        "koch_leader",
        "bi_so_leader",
        "omx_leader",
        "openarm_leader",
        "bi_openarm_leader",
        "homunculus",
        "gamepad",
        "keyboard",
        "phone",
    ):
        try:
            importlib.import_module(f"lerobot.teleoperators.{name}")
        except ImportError as err:  # an optional device SDK missing: that type just stays unavailable
            logger.debug("teleoperator %s unavailable: %s", name, err)


def parse_config(argv: list[str]):
    """The :class:`RecordConfig` of ``argv``; :class:`ConfigError` (one line) for anything unusable.

    ``--help`` prints the option table and raises ``SystemExit(0)``.
    """
    import argparse
    import contextlib
    import io

    from uttg_collect.cli import record_args
    from uttg_collect.errors import ConfigError

    if "-h" in argv or "--help" in argv:
        record_args.preload_teleop_config()
        sys.stdout.write(record_args.help_text(__doc__ or ""))
        raise SystemExit(0)
    flag, config_path, args = record_args.split_config_arg(argv)
    config_text = ""
    if config_path:
        assert flag is not None  # split_config_arg gives a path only with the flag that named it
        config_text = record_args.read_config_file(flag, config_path)
    wants_leader = record_args.source_type(args, config_text) == "leader"
    wants_plugins = wants_leader or any("discover_packages_path" in a for a in args)
    if wants_leader:
        _register_teleoperators()
    else:
        record_args.preload_teleop_config()
    if wants_plugins:
        args = _load_plugins(args)

    import draccus

    from uttg_collect.cli.record_config import RecordConfig

    args = record_args.quote_string_values(args)
    errors = io.StringIO()
    try:
        with contextlib.redirect_stderr(errors):
            return draccus.parse(config_class=RecordConfig, config_path=config_path, args=args, exit_on_error=False)
    except SystemExit as err:  # argparse's own exit despite exit_on_error=False: keep its last line
        lines = [line for line in errors.getvalue().splitlines() if line.strip()]
        message = lines[-1].split("error: ", 1)[-1] if lines else f"invalid arguments (exit {err.code})"
        raise ConfigError(record_args.draccus_message(Exception(message))) from None
    except (draccus.utils.DraccusException, argparse.ArgumentError) as err:
        raise ConfigError(record_args.draccus_message(err, args)) from None
    except (ValueError, TypeError, AttributeError, KeyError) as err:  # a config's own check, or a YAML shape
        where = f" in {flag} {config_path}" if config_path else ""
        raise ConfigError(f"invalid configuration{where}: {' '.join(str(err).split())}") from None


def record(cfg) -> int:
    """Run a recording session for a parsed :class:`RecordConfig`; returns the exit code."""
    from uttg_collect.cli.record_args import check_npz
    from uttg_collect.cli.record_config import resolve
    from uttg_collect.errors import ConfigError
    from uttg_collect.kinematics.errors import KinematicsError
    from uttg_collect.methods import UnknownMethodError
    from uttg_collect.pipeline.controls import handle_signals
    from uttg_collect.pipeline.episode_end import EpisodeEvents

    events = EpisodeEvents()
    run = _Run()
    code = None
    with handle_signals(events):
        try:
            try:
                run.res = res = resolve(cfg)  # every flag checked before anything is built or written
                if cfg.source.type == "replay" and getattr(cfg.source, "path", None):
                    check_npz("--source.path", cfg.source.path)
                if cfg.generator.explicit:  # a custom spec: planned once (modes and presets are known good)
                    _check_method(
                        res.method, cfg.robot, getattr(cfg.source, "rate_hz", None) or 25.0, cfg.generator.rate_out
                    )
                logger.info(
                    "uttg-record: %d episode(s) of %s from the %s source into %s; setting up the simulation",
                    cfg.dataset.num_episodes,
                    res.env,
                    cfg.source.type,
                    res.root,
                )
                code = _record(cfg, res, events, run)
            except (ConfigError, UnknownMethodError, KinematicsError) as err:
                print(f"uttg-record: {' '.join(str(err).split())}", file=sys.stderr)
                code = 2
            except KeyboardInterrupt:
                run.aborted = True
            finally:
                run.close()
        except KeyboardInterrupt:  # once more while closing
            run.aborted = True
    if code is not None:
        return code
    if run.aborted:
        logger.warning("aborted (a second Ctrl-C more than 1 s after the first); saved episodes are kept")
    return run.report(cfg, events)


class _Run:
    """What a recording run has built so far: closed in any case, summarized in any case."""

    def __init__(self) -> None:
        self.res: Resolved | None = None
        self.rig: Rig | None = None
        self.recorder: DatasetRecorder | RecorderProcess | None = None
        self.listener: object | None = None  # a started key listener (``stop()``), see ``start_keyboard``
        self.session: RecordingSession | None = None
        self.closed_recorder: DatasetRecorder | RecorderProcess | None = None
        self.summary: SessionSummary | None = None
        self.aborted = False

    def close(self) -> None:
        listener, self.listener = self.listener, None
        recorder, self.recorder = self.recorder, None
        rig, self.rig = self.rig, None
        if recorder is not None:
            self.closed_recorder = recorder
        for what, obj, method in (
            ("key listener", listener, "stop"),
            ("dataset recorder", recorder, "close"),
            ("simulation", rig, "close"),
        ):
            if obj is None:
                continue
            try:
                getattr(obj, method)()
            except Exception as err:  # noqa: BLE001 - closing the rest matters more; the user is told
                logger.warning("closing the %s failed: %s: %s", what, type(err).__name__, err)

    def report(self, cfg, events) -> int:
        """The end-of-run summary (also after an interrupt); returns the exit code."""
        summary = self.summary if self.summary is not None else getattr(self.session, "summary", None)
        res = self.res
        interrupted = (
            self.aborted or events.interrupted or (summary is not None and summary.stop_reason == "interrupted")
        )
        saved = list(summary.saved) if summary is not None else []
        in_dataset = getattr(self.closed_recorder, "next_index", None)
        stop = "aborted" if self.aborted else (summary.stop_reason if summary is not None else "interrupted")
        if res is None or not res.root.exists():
            print("\nNothing recorded" + (f" ({stop} before the dataset was created)" if stop else ""))
            return 130 if interrupted else 0
        print(f"\nDataset: {res.root.resolve()}")
        line = f"  {len(saved)} episode(s) saved"
        if in_dataset is not None:
            line += f" ({in_dataset} in the dataset)"
        if summary is not None:
            line += f", {summary.successes} successful"
            if summary.empty:
                line += f", {summary.empty} received no input" + ("" if cfg.dataset.save_empty else " (not saved)")
        if stop:
            line += f"; stopped: {stop}"
        print(line)
        if in_dataset and _dataset_loads(res.repo_id, res.root):
            print(
                f"  load it with LeRobotDataset({res.repo_id!r}, root={str(res.root.resolve())!r}, "
                "video_backend='pyav')"
            )
        elif not in_dataset:
            print(f"  no episodes in it yet; `uttg-record --resume true --dataset.root {res.root}` adds some")
        if interrupted:
            return 130
        if cfg.dataset.push_to_hub and saved:
            _push(res.repo_id, res.root, cfg.dataset.private)
        return 0


def _dataset_loads(repo_id: str, root: Path) -> bool:
    try:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        LeRobotDataset(repo_id, root=root, video_backend="pyav")
    except Exception as err:  # noqa: BLE001 - any failure means: do not promise that it loads
        logger.warning("the dataset at %s does not load with LeRobotDataset (%s: %s)", root, type(err).__name__, err)
        return False
    return True


def _record(cfg, res, events, run: _Run) -> int | None:
    """Build, record; an exit code for an error, None when the summary is to be printed."""
    from uttg_collect.dataset.errors import (
        DatasetError,
        DatasetExistsError,
        DatasetIncompatibleError,
        DatasetWriteError,
    )
    from uttg_collect.dataset.writer import DatasetRecorder, DatasetSpec
    from uttg_collect.envs.errors import EnvError
    from uttg_collect.kinematics.errors import KinematicsError
    from uttg_collect.methods import UnknownMethodError
    from uttg_collect.pipeline.controls import start_keyboard
    from uttg_collect.pipeline.display import make_display
    from uttg_collect.pipeline.rig import Rig, RigConfig, RigError
    from uttg_collect.pipeline.session import RecordingSession, SessionSettings, make_clock
    from uttg_collect.pipeline.source_factory import build_source
    from uttg_collect.settings import choose_clock
    from uttg_collect.sources.base import SourceError

    try:
        source = build_source(cfg.source, cfg.robot)
        run.rig = rig = Rig(
            RigConfig(
                robot=cfg.robot,
                env=res.env,
                generator=cfg.generator,
                ik=cfg.ik,
                fps=res.fps,
                cameras=tuple(res.cameras),
                width=res.width,
                height=res.height,
                geom_groups=tuple(cfg.sim.geom_groups) if cfg.sim.geom_groups else None,
            ),
            source,
        )
        choose_clock(res.clock, source.live, has_sim=True, source_name=cfg.source.type)  # the built source's say
        settings = SessionSettings(
            num_episodes=cfg.dataset.num_episodes,
            episode_time_s=res.episode_time_s,
            seed=cfg.sim.seed,
            clock=res.clock,
            task=res.task,
            progress=cfg.progress,
            save_empty=cfg.dataset.save_empty,
            labels={
                **cfg.generator.labels(),
                "source": {"config": {"type": cfg.source.type, **_jsonable_config(cfg)["source"]}},
            },
        )
        clock = make_clock(res.clock)
        rig.open_source(clock.now)  # a device or port that fails is reported before any file is written
        spec = DatasetSpec(
            repo_id=res.repo_id,
            root=res.root,
            fps=res.fps,
            robot_type=cfg.robot,
            action_names=tuple(rig.robot.action_names),
            cameras=tuple(res.cameras),
            height=res.height,
            width=res.width,
            task=res.task,
            video=cfg.dataset.video,
            vcodec=cfg.dataset.vcodec,
            vpreset=cfg.dataset.vpreset,
        )
        names = tuple(rig.robot.action_names)
    except (SourceError, RigError, UnknownMethodError, KinematicsError, EnvError, ValueError, OSError) as err:
        print(f"uttg-record: {' '.join(str(err).split()) or type(err).__name__}", file=sys.stderr)
        return 2
    if events.interrupted:
        return None  # interrupted while setting up: the summary says so
    display = None
    recorder: DatasetRecorder | RecorderProcess
    try:
        if res.clock == "wall":  # render and write in a child process: keeps the servo's ticks on time
            from uttg_collect.pipeline.recorder_process import RecorderProcess

            recorder = run.recorder = RecorderProcess(
                res.env,
                res.cameras,
                rig.render_config,
                spec,
                resume=cfg.resume,
                display_names=names if cfg.display_data else None,
                nq=rig.env.model.nq,
            )
        else:
            recorder = run.recorder = DatasetRecorder(spec, resume=cfg.resume)
            display = make_display(cfg.display_data, names)
        recorder.record_session(
            {
                "started": time.strftime("%Y-%m-%dT%H:%M:%S"),
                "resume": cfg.resume,
                "first_episode": recorder.next_index,
                "config": _jsonable_config(cfg),
                **rig.describe(),
            }
        )
        logger.info(
            "recording %d episode(s) of %s with %s (%s clock, %s in -> %g Hz out, %d fps) into %s",
            cfg.dataset.num_episodes,
            res.env,
            source.name,
            res.clock,
            f"{source.nominal_rate:g} Hz",
            cfg.generator.rate_out,
            res.fps,
            res.root,
        )
        run.listener = start_keyboard(events)
        run.session = RecordingSession(rig, settings, recorder, events, display, clock=clock)
        run.summary = run.session.run()
    except (DatasetExistsError, DatasetIncompatibleError) as err:
        print(f"uttg-record: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    except DatasetError as err:
        logger.error("%s", err)
        if isinstance(err, DatasetWriteError) and run.recorder is not None:
            recorder, run.recorder = run.recorder, None
            recorder.close()
            _try_repair(recorder.root)
        return 1
    return None


def _check_method(method: str, robot_name: str, rate_in: float, rate_out: float) -> None:
    """Build the follower once, so a method parameter out of range (``mu=7``) is refused before the sim starts."""
    from uttg_collect.cli.common import dry_run_method
    from uttg_collect.kinematics import load_robot

    robot = load_robot(robot_name)
    dry_run_method(method, robot.action_limits(), rate_in, rate_out, robot.actuator_groups, robot.home_action)


def _try_repair(root: Path) -> None:
    """After a write error: leave the saved episodes loadable right away (best effort on a failing disk)."""
    from uttg_collect.dataset.recovery import repair

    try:
        logger.info(repair(root).summary())
    except Exception as err:  # noqa: BLE001 - the user is told to run --resume true anyway
        logger.warning("could not tidy %s now (%s); `uttg-record --resume true` will", root, err)


def _jsonable_config(cfg) -> dict:
    import json

    return json.loads(json.dumps(asdict(cfg), default=str))


def _push(repo_id: str, root: Path, private: bool) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    if os.environ.get("HF_HUB_OFFLINE") == "1":
        logger.error("--dataset.push_to_hub true, but HF_HUB_OFFLINE=1: not pushing (the dataset is at %s)", root)
        return
    LeRobotDataset(repo_id, root=root, video_backend="pyav").push_to_hub(private=private)


def main(argv: list[str] | None = None) -> int:
    from uttg_collect.errors import ConfigError

    argv = sys.argv[1:] if argv is None else argv
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        cfg = parse_config(argv)
    except ConfigError as err:
        print(f"uttg-record: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("uttg-record: interrupted before recording started", file=sys.stderr)
        return 130
    level = str(cfg.log_level).upper()
    if level not in ("DEBUG", "INFO", "WARNING", "ERROR", "CRITICAL"):
        print(f"uttg-record: --log_level must be DEBUG, INFO, WARNING or ERROR, got {cfg.log_level!r}", file=sys.stderr)
        return 2
    logging.getLogger("uttg_collect").setLevel(level)
    if not sys.stderr.isatty():
        return record(cfg)
    from tqdm.contrib.logging import logging_redirect_tqdm

    with logging_redirect_tqdm():
        return record(cfg)


if __name__ == "__main__":
    sys.exit(main())
