"""``uttg-rerecord``'s configuration: draccus dataclasses (LeRobot's convention), resolved into a plan.

``--input.*`` says what to re-record, ``--robot``/``--env`` the target simulation, ``--generator.*`` and
``--ik.*`` the pipeline (the settings classes ``uttg-record`` uses), ``--dataset.*`` and ``--sim.*`` the new
dataset, ``--engine.*`` where the tasks run.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from uttg_collect.cli.record_config import RecordConfigError, SimConfig, _positive
from uttg_collect.rerecord.plan import InputSpec, RerecordPlan
from uttg_collect.settings import GeneratorSettings
from uttg_collect.settings.engine import EngineSettings
from uttg_collect.settings.ik import IKSettings


@dataclass
class InputConfig:
    #: a recorded stream (.npz: action, timestamp, episode_index [, episodes, initial_<object>_pose])
    path: str | None = None
    #: a LeRobot dataset (Hub name; read from --input.root, or LeRobot's cache, or the Hub)
    repo_id: str | None = None
    #: the dataset's local root
    root: str | None = None
    #: source episodes to re-record (default: all)
    episodes: list[int] | None = None
    #: re-sample the input as a device polled at this rate [Hz] (default: the samples as recorded)
    rate_hz: float | None = None
    #: the robot the joint input was recorded on: its FK -> TCP poses -> --robot's IK (default: joints as they are)
    source_robot: str | None = None


@dataclass
class OutputConfig:
    #: name of the new dataset; default local/<input name>_rerecord
    repo_id: str | None = None
    #: the merged dataset; default outputs/datasets/<name>_<YYYYmmdd_HHMMSS>. Shards: <root>.work/
    root: str | None = None
    #: task string of every frame; default: the env's task
    single_task: str | None = None
    fps: int | None = None
    #: episode length cap [s] (an input that ends ends the episode earlier)
    episode_time_s: float | None = None
    #: render the cameras into videos (false: no cameras at all, the fast audit)
    video: bool = True
    vcodec: str = "h264"
    vpreset: str | None = "veryfast"


@dataclass
class RerecordConfig:
    input: InputConfig = field(default_factory=InputConfig)
    #: target robot with a simulation: aloha | franka
    robot: str = "aloha"
    #: target sim env; default: the robot file's defaults.env
    env: str | None = None
    generator: GeneratorSettings = field(default_factory=GeneratorSettings)
    ik: IKSettings = field(default_factory=IKSettings)
    dataset: OutputConfig = field(default_factory=OutputConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    engine: EngineSettings = field(default_factory=EngineSettings)
    #: a progress bar over all tasks' episodes (on a terminal)
    progress: bool = True
    #: DEBUG | INFO | WARNING | ERROR
    log_level: str = "INFO"


def _name(inp: InputConfig) -> str:
    if inp.path:
        return Path(inp.path).stem
    return str(inp.repo_id or Path(str(inp.root)).name).split("/")[-1]


def resolve(cfg: RerecordConfig, num_source_episodes: int) -> RerecordPlan:
    """The plan of ``cfg`` for an input of ``num_source_episodes`` episodes (:class:`RecordConfigError`)."""
    from uttg_collect.kinematics.errors import RobotConfigError
    from uttg_collect.kinematics.robot_defaults import load_robot_defaults

    ds, sim = cfg.dataset, cfg.sim
    _positive(ds.fps, "--dataset.fps", " [frames/s]")
    _positive(ds.episode_time_s, "--dataset.episode_time_s", " [s]")
    _positive(sim.width, "--sim.width", " [px]")
    _positive(sim.height, "--sim.height", " [px]")
    _positive(cfg.input.rate_hz, "--input.rate_hz", " [Hz]")
    try:
        defaults = load_robot_defaults(cfg.robot)
    except RobotConfigError as err:
        raise RecordConfigError(f"--robot {cfg.robot}: {' '.join(str(err).split())}") from None
    env = cfg.env or defaults.env
    if not env:
        raise RecordConfigError(f"--robot {cfg.robot!r} has no default simulation; pass --env")
    episodes = list(range(num_source_episodes)) if cfg.input.episodes is None else list(cfg.input.episodes)
    bad = [i for i in episodes if not 0 <= i < num_source_episodes]
    if bad or not episodes:
        raise RecordConfigError(
            f"--input.episodes {bad or episodes}: the input has episodes 0..{num_source_episodes - 1}"
        )
    repo_id = ds.repo_id or f"local/{_name(cfg.input)}_rerecord"
    if ds.root:
        root = Path(ds.root).expanduser()
    else:
        root = Path("outputs") / "datasets" / f"{repo_id.split('/')[-1]}_{time.strftime('%Y%m%d_%H%M%S')}"
    inp = cfg.input
    return RerecordPlan(
        input=InputSpec(inp.path, inp.repo_id, inp.root, inp.rate_hz, inp.source_robot),
        robot=cfg.robot,
        env=env,
        fps=int(ds.fps or defaults.fps),
        task=ds.single_task or defaults.task,
        repo_id=repo_id,
        root=str(root),
        work_dir=str(root.with_name(root.name + ".work")),
        episodes=tuple(episodes),
        tasks=cfg.engine.task_count(len(episodes)),
        generator=cfg.generator,
        ik=cfg.ik,
        cameras=tuple(sim.cameras if sim.cameras is not None else defaults.cameras),
        width=int(sim.width or defaults.width),
        height=int(sim.height or defaults.height),
        geom_groups=tuple(sim.geom_groups) if sim.geom_groups else None,
        video=ds.video,
        vcodec=ds.vcodec,
        vpreset=ds.vpreset,
        seed=sim.seed,
        episode_time_s=float(ds.episode_time_s or defaults.episode_time_s),
    )
