"""``uttg-record``'s configuration: draccus dataclasses (LeRobot's convention), per-robot defaults, modes.

Every field is a flag (``--dataset.num_episodes 5``) and a YAML key (``--config configs/record_aloha.yaml``);
flags override the file. Fields left at ``None`` take the robot's default from :data:`ROBOT_DEFAULTS`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from uttg_collect.sources.configs import ScriptedSourceConfig, SourceConfig

ROBOT_DEFAULTS: dict[str, dict] = {
    "aloha": {"fps": 50, "cameras": ["top"], "width": 640, "height": 480, "episode_time_s": 20.0,
              "task": "Pick up the cube with the right arm and transfer it to the left arm."},
    "franka": {"fps": 30, "cameras": ["front", "wrist"], "width": 320, "height": 240, "episode_time_s": 15.0,
               "task": "Pick up the red cube and lift it."},
}


class RecordConfigError(ValueError):
    """A flag combination that cannot work; the message says which flag to change."""


@dataclass
class DatasetConfig:
    #: dataset name; default local/uttg_<env>
    repo_id: str | None = None
    #: where to write; default outputs/datasets/<name>_<YYYYmmdd_HHMMSS>
    root: str | None = None
    #: task string stored with every frame; default: the env's task
    single_task: str | None = None
    num_episodes: int = 3
    #: episode length cap [s] (the scripted and replay sources end earlier when done)
    episode_time_s: float | None = None
    #: frames per second of the dataset, independent of input and output rates (ALOHA 50, Franka 30)
    fps: int | None = None
    video: bool = True
    #: video codec: h264 (default here: ~2.5x less CPU per frame than libsvtav1, and smaller files for these
    #: renders at LeRobot's GOP of 2) or LeRobot's default libsvtav1
    vcodec: str = "h264"
    #: encoder speed preset; null = the codec's default (libsvtav1: LeRobot's 12)
    vpreset: str | None = "veryfast"
    push_to_hub: bool = False
    private: bool = False


@dataclass
class SimConfig:
    #: cameras recorded as observation.images.<camera>; default ALOHA [top], Franka [front, wrist]
    cameras: list[str] | None = None
    width: int | None = None
    height: int | None = None
    #: episode i of the dataset uses scene seed seed + i
    seed: int = 0
    #: MuJoCo geom groups to render (e.g. [0, 1, 3]: the Panda's coarse meshes, ~2.5x faster)
    geom_groups: list[int] | None = None


@dataclass
class RecordConfig:
    robot: str = "aloha"
    #: sim env; default ALOHA aloha_transfer_cube, Franka franka_pick_cube
    env: str | None = None
    source: SourceConfig = field(default_factory=ScriptedSourceConfig)
    #: smooth | fast | precise | rapid (uttg-smooth, uttg-fast, uttg-precise+kf, uttg-rapid+kf)
    mode: str = "smooth"
    #: Kalman predictor on (the +kf variants) or off
    predict: bool = True
    #: any uttg_collect.methods spec (zoh, linear, ruckig, uttg-rapid:mu=0.3, ...); overrides mode/predict
    method: str | None = None
    #: joint command (servo) rate [Hz]
    output_rate: float = 200.0
    #: auto (wall for leader/pose_stream, sim otherwise) | sim | wall
    clock: str = "auto"
    #: no input for this long: the command comes to rest (live) [s]
    watchdog_s: float = 0.5
    #: PlaCo posture weight for pose inputs (None = PlaCo IK's own default)
    ik_posture_weight: float | None = 1e-4
    dataset: DatasetConfig = field(default_factory=DatasetConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    #: repair an interrupted dataset at --dataset.root and add --dataset.num_episodes episodes to it
    resume: bool = False
    #: stream frames to the rerun viewer (needs the viz extra: uv sync --extra viz)
    display_data: bool = False
    progress: bool = True
    log_level: str = "INFO"


def method_for(mode: str, predict: bool) -> str:
    """The method spec of ``--mode`` with or without the predictor."""
    from uttg_collect.methods import MODES, method_for_mode

    if mode not in MODES:
        raise RecordConfigError(f"--mode {mode!r} is not one of {', '.join(MODES)}")
    return method_for_mode(mode, predict)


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


def resolve(cfg: RecordConfig, live_source: bool) -> Resolved:
    from uttg_collect.pipeline.rig import DEFAULT_ENVS

    defaults = ROBOT_DEFAULTS.get(cfg.robot, ROBOT_DEFAULTS["aloha"])
    env = cfg.env or DEFAULT_ENVS.get(cfg.robot)
    if env is None:
        known = sorted(DEFAULT_ENVS.values())
        raise RecordConfigError(f"--robot {cfg.robot!r} has no default sim; pass --env (one of {known})")
    method = cfg.method or method_for(cfg.mode, cfg.predict)
    clock = cfg.clock
    if clock == "auto":
        clock = "wall" if live_source else "sim"
    if clock not in ("sim", "wall"):
        raise RecordConfigError(f"--clock must be auto, sim or wall, got {cfg.clock!r}")
    if live_source and clock == "sim":
        raise RecordConfigError(f"--source.type {cfg.source.type} is live input: it needs --clock wall (or auto)")
    ds = cfg.dataset
    if ds.num_episodes < 1:
        raise RecordConfigError("--dataset.num_episodes must be >= 1")
    repo_id = ds.repo_id or f"local/uttg_{env}"
    if ds.root:
        root = Path(ds.root).expanduser()
    elif cfg.resume:
        raise RecordConfigError("--resume true needs --dataset.root (the dataset to continue)")
    else:
        root = Path("outputs") / "datasets" / f"{repo_id.split('/')[-1]}_{time.strftime('%Y%m%d_%H%M%S')}"
    fps = ds.fps or defaults["fps"]
    time_s = ds.episode_time_s or defaults["episode_time_s"]
    if fps <= 0 or time_s <= 0 or cfg.output_rate <= 0:
        raise RecordConfigError("--dataset.fps, --dataset.episode_time_s and --output_rate must be > 0")
    return Resolved(
        robot=cfg.robot, env=env, method=method, clock=clock, fps=int(fps),
        cameras=list(cfg.sim.cameras if cfg.sim.cameras is not None else defaults["cameras"]),
        width=int(cfg.sim.width or defaults["width"]), height=int(cfg.sim.height or defaults["height"]),
        episode_time_s=float(time_s), task=ds.single_task or defaults["task"], repo_id=repo_id, root=root,
    )
