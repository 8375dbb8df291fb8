"""``uttg-record``: teleoperate a simulated ALOHA or Franka through UTTG and record a LeRobot v3 dataset.

    uttg-record                                   # ALOHA transfer cube, scripted operator, 3 episodes
    uttg-record --config configs/record_franka.yaml --dataset.num_episodes 10
    uttg-record --source.type replay --source.path recordings.npz --mode precise
    uttg-record --source.type pose_stream --source.port 5005 --clock wall
    uttg-record --resume true --dataset.root outputs/datasets/NAME

Flags follow LeRobot's draccus convention (``--dataset.repo_id local/x``, ``--source.teleop.type so101_leader``);
``--config FILE.yaml`` loads a preset, flags override it. See ``configs/record_*.yaml`` for every option.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from dataclasses import asdict
from pathlib import Path

logger = logging.getLogger("uttg_collect.record")


def _split_config_arg(argv: list[str]) -> tuple[str | None, list[str]]:
    """Take ``--config PATH`` / ``--config=PATH`` (or LeRobot's ``--config_path``) out of ``argv``."""
    config_path, rest, i = None, [], 0
    while i < len(argv):
        arg = argv[i]
        name, eq, value = arg.partition("=")
        if name in ("--config", "--config_path"):
            if eq:
                config_path = value
            elif i + 1 < len(argv):
                config_path, i = argv[i + 1], i + 1
            else:
                raise SystemExit(f"{name} needs a file path")
        else:
            rest.append(arg)
        i += 1
    return config_path, rest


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

    for name in ("so_leader", "koch_leader", "bi_so_leader", "omx_leader", "openarm_leader", "bi_openarm_leader",
                 "homunculus", "gamepad", "keyboard"):
        try:
            importlib.import_module(f"lerobot.teleoperators.{name}")
        except ImportError as err:  # an optional device SDK missing: that type just stays unavailable
            logger.debug("teleoperator %s unavailable: %s", name, err)


def parse_config(argv: list[str]):
    import draccus

    from uttg_collect.cli.record_config import RecordConfig

    config_path, args = _split_config_arg(argv)
    if config_path and not Path(config_path).is_file():
        raise SystemExit(f"--config {config_path}: no such file")
    mentions_leader = "leader" in " ".join(args) or (config_path and "leader" in Path(config_path).read_text())
    if mentions_leader:
        _register_teleoperators()
    args = _load_plugins(args)
    return draccus.parse(config_class=RecordConfig, config_path=config_path, args=args)


def record(cfg) -> int:
    """Run a recording session for a parsed :class:`RecordConfig`; returns the exit code."""
    from uttg_collect.cli.record_config import RecordConfigError, resolve
    from uttg_collect.dataset.errors import DatasetError, DatasetWriteError
    from uttg_collect.dataset.writer import DatasetRecorder, DatasetSpec
    from uttg_collect.envs.errors import EnvError
    from uttg_collect.kinematics.errors import KinematicsError
    from uttg_collect.methods import UnknownMethodError
    from uttg_collect.pipeline.controls import handle_signals, start_keyboard
    from uttg_collect.pipeline.display import make_display
    from uttg_collect.pipeline.episode_end import EpisodeEvents
    from uttg_collect.pipeline.rig import Rig, RigConfig, RigError
    from uttg_collect.pipeline.session import RecordingSession, SessionSettings, make_clock
    from uttg_collect.pipeline.source_factory import build_source
    from uttg_collect.sources.base import SourceError

    rig = recorder = listener = None
    try:
        source = build_source(cfg.source, cfg.robot)
        res = resolve(cfg, source.live)
        rig = Rig(RigConfig(robot=cfg.robot, env=res.env, method=res.method, output_rate=cfg.output_rate,
                            fps=res.fps, cameras=tuple(res.cameras), width=res.width, height=res.height,
                            geom_groups=tuple(cfg.sim.geom_groups) if cfg.sim.geom_groups else None,
                            watchdog_s=cfg.watchdog_s, ik_posture_weight=cfg.ik_posture_weight), source)
        events = EpisodeEvents()
        settings = SessionSettings(
            num_episodes=cfg.dataset.num_episodes, episode_time_s=res.episode_time_s, seed=cfg.sim.seed,
            clock=res.clock, task=res.task, progress=cfg.progress,
            labels={"mode": None if cfg.method else cfg.mode, "predict": None if cfg.method else cfg.predict,
                    "source": {"config": {"type": cfg.source.type, **_jsonable_config(cfg)["source"]}}},
        )
        clock = make_clock(res.clock)
        rig.open_source(clock.now)  # a device or port that fails is reported before any file is written
        spec = DatasetSpec(
            repo_id=res.repo_id, root=res.root, fps=res.fps, robot_type=cfg.robot,
            action_names=tuple(rig.robot.action_names), cameras=tuple(res.cameras), height=res.height,
            width=res.width, task=res.task, video=cfg.dataset.video, vcodec=cfg.dataset.vcodec,
            vpreset=cfg.dataset.vpreset)
        names = tuple(rig.robot.action_names)
        display = None
        if res.clock == "wall":  # render and write in a child process: keeps the servo's ticks on time
            from uttg_collect.pipeline.recorder_process import RecorderProcess

            recorder = RecorderProcess(res.env, res.cameras, rig.render_config, spec, resume=cfg.resume,
                                       display_names=names if cfg.display_data else None, nq=rig.env.model.nq)
        else:
            recorder = DatasetRecorder(spec, resume=cfg.resume)
            display = make_display(cfg.display_data, names)
        recorder.record_session({"started": time.strftime("%Y-%m-%dT%H:%M:%S"), "resume": cfg.resume,
                                 "first_episode": recorder.next_index, "config": _jsonable_config(cfg),
                                 **rig.describe()})
        logger.info("recording %d episode(s) of %s with %s (%s clock, %s in -> %g Hz out, %d fps) into %s",
                    cfg.dataset.num_episodes, res.env, source.name, res.clock, f"{source.nominal_rate:g} Hz",
                    cfg.output_rate, res.fps, res.root)
        with handle_signals(events):
            listener = start_keyboard(events)
            session = RecordingSession(rig, settings, recorder, events, display, clock=clock)
            summary = session.run()
    except (RecordConfigError, SourceError, RigError, UnknownMethodError, KinematicsError, EnvError) as err:
        logger.error("%s", err)
        return 2
    except DatasetError as err:
        logger.error("%s", err)
        if isinstance(err, DatasetWriteError) and recorder is not None:
            _try_repair(recorder.root)
        return 1
    finally:
        if listener is not None:
            listener.stop()
        if recorder is not None:
            recorder.close()
        if rig is not None:
            rig.close()
    print(f"\nDataset: {res.root.resolve()}")
    print(f"  {len(summary.saved)} episode(s) saved ({recorder.next_index} in the dataset), "
          f"{summary.successes} successful" + (f"; stopped: {summary.stop_reason}" if summary.stop_reason else ""))
    print(f"  load it with LeRobotDataset({res.repo_id!r}, root={str(res.root.resolve())!r}, video_backend='pyav')")
    if cfg.dataset.push_to_hub and summary.saved:
        _push(res.repo_id, res.root, cfg.dataset.private)
    return 130 if summary.stop_reason == "interrupted" else 0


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
    from tqdm.contrib.logging import logging_redirect_tqdm

    argv = sys.argv[1:] if argv is None else argv
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    cfg = parse_config(argv)
    logging.getLogger("uttg_collect").setLevel(cfg.log_level.upper())
    with logging_redirect_tqdm():
        return record(cfg)


if __name__ == "__main__":
    sys.exit(main())
