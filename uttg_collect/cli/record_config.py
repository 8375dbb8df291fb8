"""``uttg-record``'s configuration: draccus dataclasses (LeRobot's convention), resolved against the robot.

Every field is a flag (``--dataset.num_episodes 5``) and a YAML key (``--config configs/record_aloha.yaml``);
flags override the file. Fields left at ``None`` (``null``) take the ``defaults:`` block of the robot's parameter
file (``configs/robots/<robot>.yaml``); 0 is never "default": a rate, size or duration of 0 or less is refused
(:class:`RecordConfigError`). The generator's settings are ``--generator.*`` (:class:`GeneratorSettings`, shared
with the LeRobot teleoperator), pose-input IK is ``--ik.*``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from uttg_collect.cli.record_args import preload_teleop_config
from uttg_collect.errors import ConfigError
from uttg_collect.kinematics.robot_defaults import RobotDefaults, load_robot_defaults
from uttg_collect.settings import GeneratorSettings, choose_clock
from uttg_collect.settings.ik import IKSettings

preload_teleop_config()  # before sources.configs: its LeRobot import then skips torch (see record_args)
from uttg_collect.sources.configs import ScriptedSourceConfig, SourceConfig  # noqa: E402

#: source types that read live input (they need the wall clock)
LIVE_SOURCES = ("pose_stream", "webxr", "leader")


class RecordConfigError(ConfigError):
    """A flag combination that cannot work; the message says which flag to change."""


@dataclass
class DatasetConfig:
    #: dataset name; default local/uttg_<env>
    repo_id: str | None = None
    #: where to write; default outputs/datasets/<name>_<YYYYmmdd_HHMMSS>
    root: str | None = None
    #: task string stored with every frame; default: the env's task
    single_task: str | None = None
    #: episodes to save (discarded and empty episodes are re-recorded)
    num_episodes: int = 3
    #: episode length cap [s] (the scripted and replay sources end earlier when done)
    episode_time_s: float | None = None
    #: frames per second of the dataset, independent of input and output rates (ALOHA 50, Franka 30)
    fps: int | None = None
    #: store camera images as videos (false: no camera images)
    video: bool = True
    #: video codec: h264 (default here: ~2.5x less CPU per frame than libsvtav1, and smaller files for these
    #: renders at LeRobot's GOP of 2) or LeRobot's default libsvtav1
    vcodec: str = "h264"
    #: encoder speed preset; null = the codec's default (libsvtav1: LeRobot's 12)
    vpreset: str | None = "veryfast"
    #: upload the dataset to the Hugging Face Hub when done
    push_to_hub: bool = False
    #: with push_to_hub: make the Hub repository private
    private: bool = False
    #: keep episodes that received no valid input (by default they are reported and not saved)
    save_empty: bool = False


@dataclass
class SimConfig:
    #: cameras recorded as observation.images.<camera>; default: the robot's (ALOHA [top], Franka [front, wrist])
    cameras: list[str] | None = None
    #: camera image width [px]; default: the robot's (ALOHA 640, Franka 320)
    width: int | None = None
    #: camera image height [px]; default: the robot's (ALOHA 480, Franka 240)
    height: int | None = None
    #: episode i of the dataset uses scene seed seed + i
    seed: int = 0
    #: MuJoCo geom groups to render (e.g. [0, 1, 3]: the Panda's coarse meshes, ~2.5x faster)
    geom_groups: list[int] | None = None


@dataclass
class RecordConfig:
    #: robot with a simulation: aloha | franka
    robot: str = "aloha"
    #: sim env; default: the robot file's defaults.env (ALOHA aloha_transfer_cube, Franka franka_pick_cube)
    env: str | None = None
    source: SourceConfig = field(default_factory=ScriptedSourceConfig)
    #: the trajectory generator: mode, predict, method, rate_out, watchdog_s
    generator: GeneratorSettings = field(default_factory=GeneratorSettings)
    #: auto (wall for leader/pose_stream, sim otherwise) | sim | wall
    clock: str = "auto"
    #: pose inputs: PlaCo IK settings
    ik: IKSettings = field(default_factory=IKSettings)
    dataset: DatasetConfig = field(default_factory=DatasetConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    #: repair an interrupted dataset at --dataset.root and add --dataset.num_episodes episodes to it
    resume: bool = False
    #: stream frames to the rerun viewer (needs the viz extra: uv sync --extra viz)
    display_data: bool = False
    #: progress bar per episode on a terminal (one log line per episode otherwise)
    progress: bool = True
    #: DEBUG | INFO | WARNING | ERROR
    log_level: str = "INFO"


@dataclass
class Resolved:
    """The config with every default filled in."""

    robot: str
    env: str
    method: str
    clock: str
    fps: int
    cameras: list[str]
    width: int
    height: int
    episode_time_s: float
    task: str
    repo_id: str
    root: Path


def _positive(value: float | None, flag: str, unit: str = "", nullable: bool = True) -> None:
    """``None`` passes (the default applies) when ``nullable``; anything else must be a finite number > 0."""
    if value is None and nullable:
        return
    if (
        value is None
        or isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or value <= 0
    ):
        either = " (or null for the default)" if nullable else ""
        raise RecordConfigError(f"{flag} must be a number > 0{unit}{either}, got {value!r}")


def check_numbers(cfg: RecordConfig) -> None:
    """Refuse 0, negative and non-finite rates, sizes and durations; ``None`` means the default."""
    ds, sim, src = cfg.dataset, cfg.sim, cfg.source
    if isinstance(ds.num_episodes, bool) or ds.num_episodes < 1:
        raise RecordConfigError(f"--dataset.num_episodes must be an integer >= 1, got {ds.num_episodes!r}")
    _positive(ds.fps, "--dataset.fps", " [frames/s]")
    _positive(ds.episode_time_s, "--dataset.episode_time_s", " [s]")
    _positive(sim.width, "--sim.width", " [px]")
    _positive(sim.height, "--sim.height", " [px]")
    _positive(getattr(src, "rate_hz", None), "--source.rate_hz", " [Hz]")
    for name in ("latency_ms", "delay_ms", "jitter_ms"):
        value = getattr(src, name, None)
        if value is not None and not (math.isfinite(value) and value >= 0):
            raise RecordConfigError(f"--source.{name} must be a number >= 0 [ms], got {value!r}")
    port = getattr(src, "port", None)
    if port is not None and not (isinstance(port, int) and 1 <= port <= 65535):
        raise RecordConfigError(f"--source.port must be a UDP port 1..65535, got {port!r}")


def check_robot(cfg: RecordConfig) -> tuple[str, RobotDefaults]:
    """The env to simulate and the robot's defaults; refuses a robot without a simulation (naming the robots
    that have one)."""
    from uttg_collect.kinematics.errors import RobotConfigError
    from uttg_collect.kinematics.robot_config import available_robots

    def simulated() -> dict[str, str]:
        found = {}
        for name in available_robots():
            try:
                env = load_robot_defaults(name).env
            except RobotConfigError:
                continue
            if env:
                found[name] = env
        return found

    try:
        defaults = load_robot_defaults(cfg.robot)
    except RobotConfigError as err:
        if Path(cfg.robot).expanduser().is_file():
            raise RecordConfigError(f"--robot {cfg.robot}: {err}") from None
        robots = ", ".join(sorted(simulated()))
        raise RecordConfigError(
            f"--robot {cfg.robot!r} is not a known robot; robots with a simulation: {robots}"
        ) from None
    env = cfg.env or defaults.env
    if env is None:
        known = ", ".join(sorted(set(simulated().values())))
        raise RecordConfigError(
            f"--robot {cfg.robot!r} has no default simulation (no defaults.env in its file); "
            f"pass --env (one of {known})"
        )
    return env, defaults


def resolve(cfg: RecordConfig, live_source: bool | None = None) -> Resolved:
    """Every default filled in; ``live_source`` defaults to what ``--source.type`` implies."""
    if live_source is None:
        live_source = cfg.source.type in LIVE_SOURCES
    check_numbers(cfg)
    env, defaults = check_robot(cfg)
    method = cfg.generator.method_spec()
    clock = choose_clock(cfg.clock, live_source, has_sim=True, source_name=cfg.source.type)
    ds = cfg.dataset
    repo_id = ds.repo_id or f"local/uttg_{env}"
    if ds.root:
        root = Path(ds.root).expanduser()
        if not cfg.resume and root.exists() and (not root.is_dir() or any(root.iterdir())):
            raise RecordConfigError(
                f"--dataset.root {ds.root} already exists; pass --resume true to repair and "
                "continue it, or choose another --dataset.root"
            )
    elif cfg.resume:
        raise RecordConfigError("--resume true needs --dataset.root (the dataset to continue)")
    else:
        root = Path("outputs") / "datasets" / f"{repo_id.split('/')[-1]}_{time.strftime('%Y%m%d_%H%M%S')}"
    fps = ds.fps if ds.fps is not None else defaults.fps
    time_s = ds.episode_time_s if ds.episode_time_s is not None else defaults.episode_time_s
    return Resolved(
        robot=cfg.robot,
        env=env,
        method=method,
        clock=clock,
        fps=int(fps),
        cameras=list(cfg.sim.cameras if cfg.sim.cameras is not None else defaults.cameras),
        width=int(cfg.sim.width if cfg.sim.width is not None else defaults.width),
        height=int(cfg.sim.height if cfg.sim.height is not None else defaults.height),
        episode_time_s=float(time_s),
        task=ds.single_task or defaults.task,
        repo_id=repo_id,
        root=root,
    )
