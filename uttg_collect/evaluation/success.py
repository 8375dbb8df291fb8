"""Human-replay success benchmark: real recordings, thinned to a low input rate, driven through an
up-conversion method at the output rate in a simulated task, scored by task success.

``replay`` is the reference: the native-rate actions held between samples (the recording as it was made,
gym-aloha's 50 Hz control loop). Every other method receives the stream re-sampled at ``rate_in`` (every k-th
native sample, or the native stream interpolated at the new stamps when the ratio is not an integer), each
sample arriving at its own stamp, and its ``state(t)`` is sent to the sim at every output tick ``k / rate_out``.
The robot starts at the env's reset pose; the follower is reset there at t = 0, when the first input arrives.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uttg_collect.errors import UttgError
from uttg_collect.trajectory.limits import JointLimits

logger = logging.getLogger(__name__)

REPLAY = "replay"
#: benchmark task -> (env name, robot name for ``load_robot``, default video camera)
TASKS: dict[str, tuple[str, str, str]] = {
    "aloha_transfer_cube": ("aloha_transfer_cube", "aloha", "top"),
    "aloha_insertion": ("aloha_insertion", "aloha", "top"),
    "franka_pick_cube": ("franka_pick_cube", "franka", "front"),
}
#: project-chosen planning limits used until the robot's parameter file is available (not vendor data)
FALLBACK_VELOCITY = math.pi
FALLBACK_ACCELERATION = 20.0
FALLBACK_JERK = 1000.0


class RecordingFormatError(UttgError, ValueError):
    """A recordings file without the keys or shapes the benchmark needs."""


@dataclass(frozen=True)
class Recording:
    """One recorded episode: native-rate actions and the initial object poses of its scene."""

    episode: int
    t: np.ndarray  # (N,) seconds from episode start
    actions: np.ndarray  # (N, A)
    poses: dict[str, np.ndarray]  # reset keyword (e.g. "cube_pose") -> (7,)
    fps: float

    @property
    def duration(self) -> float:
        return len(self.t) / self.fps


def load_recordings(path: str | Path, episodes: Sequence[int] | None = None) -> list[Recording]:
    """Episodes of an ``.npz`` with ``action``, ``episode_index``, ``episodes``, ``fps`` and ``initial_*_pose``."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"recordings file {path} does not exist")
    with np.load(path) as npz:
        data = {key: npz[key] for key in npz.files}
    missing = [key for key in ("action", "episode_index", "episodes", "fps") if key not in data]
    if missing:
        raise RecordingFormatError(f"{path.name} lacks {missing}; see the shared data README for the layout")
    pose_keys = {key: key[len("initial_") :] for key in data if key.startswith("initial_") and key.endswith("_pose")}
    fps = float(data["fps"])
    ids = [int(e) for e in data["episodes"]]
    wanted = ids if episodes is None else list(episodes)
    unknown = sorted(set(wanted) - set(ids))
    if unknown:
        raise RecordingFormatError(f"episodes {unknown} are not in {path.name} (it has {ids[0]}..{ids[-1]})")
    recordings = []
    for episode in wanted:
        row = ids.index(episode)
        mask = data["episode_index"] == episode
        actions = np.asarray(data["action"][mask], dtype=float)
        if "timestamp" in data:
            # float32 stamps (0.04 -> 0.0400000028): round to 1 us so inputs land on their output tick
            t = np.round(np.asarray(data["timestamp"][mask], dtype=float), 6)
        else:
            t = np.arange(len(actions)) / fps
        poses = {kw: np.asarray(data[key][row], dtype=float) for key, kw in pose_keys.items()}
        recordings.append(Recording(episode=episode, t=t - t[0], actions=actions, poses=poses, fps=fps))
    return recordings


def resample(t: np.ndarray, q: np.ndarray, rate_in: float, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """The stream as a ``rate_in`` source would have sent it: every k-th sample, else interpolated stamps."""
    ratio = fps / rate_in
    k = round(ratio)
    if k >= 1 and math.isclose(ratio, k, rel_tol=1e-9):
        return t[::k].copy(), q[::k].copy()
    stamps = np.arange(0.0, t[-1] + 1e-9, 1.0 / rate_in)
    return stamps, np.column_stack([np.interp(stamps, t, q[:, j]) for j in range(q.shape[1])])


@dataclass
class EpisodeResult:
    method: str
    episode: int
    max_reward: float
    success: bool
    reason: str | None = None
    clipped_commands: int = 0
    sim_seconds: float = 0.0
    wall_seconds: float = 0.0


@dataclass
class MethodSummary:
    success_rate: float
    successes: int
    episodes: int
    mean_max_reward: float
    max_rewards: list[float] = field(default_factory=list)
    failures: dict[int, str] = field(default_factory=dict)


class _VideoTap:
    """Writes a frame whenever the simulated clock passes the next frame time (no-op without a writer)."""

    def __init__(self, env: Any, writer: Any | None, camera: str | None, fps: float) -> None:
        self.env, self.writer, self.camera, self.period = env, writer, camera, 1.0 / fps
        self.next_t = 0.0

    def __call__(self) -> None:
        if self.writer is None:
            return
        while self.env.time + 1e-9 >= self.next_t:
            self.writer.write(self.env.render([self.camera])[self.camera])
            self.next_t += self.period


def _reset(env: Any, rec: Recording) -> None:
    # Recorded initial poses when the file has them, else a scene drawn from the episode id (reproducible).
    if rec.poses:
        env.reset(**rec.poses, render=False)
    else:
        env.reset(seed=rec.episode, render=False)


def run_replay(env: Any, rec: Recording, stop_on_success: bool = True, tap: _VideoTap | None = None) -> None:
    """Native-rate actions, each held until the next sample (gym-aloha's control loop)."""
    _reset(env, rec)
    for i, action in enumerate(rec.actions):
        if tap:
            tap()
        status = env.step_until((i + 1) / rec.fps, action)
        if status.done or (stop_on_success and status.success):
            break


def run_follower(
    env: Any,
    rec: Recording,
    follower: Any,
    rate_in: float,
    rate_out: float,
    stop_on_success: bool = True,
    tap: _VideoTap | None = None,
) -> None:
    """Inputs at ``rate_in`` into ``follower``; its state sent to the sim at every output tick."""
    _reset(env, rec)
    t_in, q_in = resample(rec.t, rec.actions, rate_in, rec.fps)
    follower.reset(0.0, env.home_action)
    j = 0
    for k in range(int(round(rec.duration * rate_out))):
        t = k / rate_out
        while j < len(t_in) and t_in[j] <= t + 1e-9:
            follower.push(float(t_in[j]), q_in[j])
            j += 1
        q, _, _ = follower.state(t)
        if tap:
            tap()
        status = env.step_until((k + 1) / rate_out, q)
        if status.done or (stop_on_success and status.success):
            break


def robot_limits(robot: str, env: Any) -> JointLimits:
    """The robot's action limits from the kinematics package, else the env's joint ranges + fallback v/a/j."""
    try:
        from uttg_collect.kinematics.robot_config import load_robot

        limits = load_robot(robot).action_limits()
        if limits.num_joints == env.action_dim:
            return limits
        logger.warning("%s limits have %d joints, the env %d: using fallback", robot, limits.num_joints, env.action_dim)
    except (ImportError, KeyError, FileNotFoundError, ValueError) as err:
        logger.warning("robot config %r unavailable (%s): using the MJCF ranges with project-chosen v/a/j", robot, err)
    n = env.action_dim
    return JointLimits(
        lower=env.action_lower,
        upper=env.action_upper,
        velocity=np.full(n, FALLBACK_VELOCITY),
        acceleration=np.full(n, FALLBACK_ACCELERATION),
        jerk=np.full(n, FALLBACK_JERK),
        names=env.action_names,
    )


FollowerFactory = Callable[[str, JointLimits, float, float], Any]


def robot_factory(robot: str) -> FollowerFactory:
    """``make_follower`` with the robot's actuator groups (each arm and gripper planned on its own)."""
    from uttg_collect.methods import make_follower

    try:
        from uttg_collect.kinematics.robot_config import load_robot

        groups = load_robot(robot).actuator_groups
    except (ImportError, KeyError, FileNotFoundError, ValueError):
        groups = None

    def factory(spec: str, limits: JointLimits, rate_in: float, rate_out: float) -> Any:
        usable = groups if groups and sum(len(g) for g in groups) == limits.num_joints else None
        return make_follower(spec, limits, rate_in, rate_out, usable)

    return factory


@dataclass
class SuccessBenchmark:
    """Runs methods x episodes on one task; ``run(rate_in)`` returns ``{method: MethodSummary}``."""

    task: str
    recordings: list[Recording]
    methods: list[str]
    rate_out: float
    video_dir: Path | None = None
    video_camera: str | None = None  # None: the task's default camera
    video_size: tuple[int, int] = (640, 480)
    factory: FollowerFactory | None = None  # None: make_follower with the robot's actuator groups
    progress: bool = True
    _replay_cache: dict[int, EpisodeResult] = field(default_factory=dict, init=False)

    def __post_init__(self) -> None:
        if self.task not in TASKS:
            raise ValueError(f"unknown task {self.task!r}; choose one of {sorted(TASKS)}")
        from uttg_collect.envs import make_env
        from uttg_collect.envs.rendering import RenderConfig

        env_name, self.robot, default_camera = TASKS[self.task]
        self.video_camera = self.video_camera or default_camera
        cameras = [self.video_camera] if self.video_dir else None
        width, height = self.video_size
        self.env = make_env(env_name, cameras=cameras, render=RenderConfig(width=width, height=height))
        self.limits = robot_limits(self.robot, self.env)
        if self.factory is None:
            self.factory = robot_factory(self.robot)

    def close(self) -> None:
        self.env.close()

    def _episode(self, method: str, rec: Recording, rate_in: float) -> EpisodeResult:
        if method == REPLAY and rec.episode in self._replay_cache:
            return self._replay_cache[rec.episode]
        writer = None
        if self.video_dir is not None:
            from uttg_collect.envs.video import Mp4Writer

            label = method if method == REPLAY else f"{method}_{rate_in:g}hz"
            writer = Mp4Writer(self.video_dir / f"{label}_ep{rec.episode:03d}.mp4".replace("+", "_"), rec.fps)
        tap = _VideoTap(self.env, writer, self.video_camera, rec.fps) if writer else None
        started = time.perf_counter()
        try:
            if method == REPLAY:
                run_replay(self.env, rec, stop_on_success=writer is None, tap=tap)
            else:
                assert self.factory is not None  # set by __post_init__
                follower = self.factory(method, self.limits, rate_in, self.rate_out)
                run_follower(self.env, rec, follower, rate_in, self.rate_out, stop_on_success=writer is None, tap=tap)
        finally:
            if writer is not None:
                writer.close()
        status = self.env.status()
        result = EpisodeResult(
            method=method,
            episode=rec.episode,
            max_reward=status.max_reward,
            success=status.success,
            reason=status.reason,
            clipped_commands=status.clipped_commands,
            sim_seconds=status.time,
            wall_seconds=time.perf_counter() - started,
        )
        if method == REPLAY:
            self._replay_cache[rec.episode] = result
        return result

    def run(self, rate_in: float) -> dict[str, MethodSummary]:
        from tqdm import tqdm

        jobs = [(m, r) for m in self.methods for r in self.recordings]
        results: dict[str, list[EpisodeResult]] = {m: [] for m in self.methods}
        bar = tqdm(jobs, desc=f"success @ {rate_in:g} Hz in", unit="ep", disable=None if self.progress else True)
        for method, rec in bar:
            bar.set_postfix_str(method)
            results[method].append(self._episode(method, rec, rate_in))
        return {method: summarize(res) for method, res in results.items()}


def summarize(results: list[EpisodeResult]) -> MethodSummary:
    successes = sum(r.success for r in results)
    n = len(results)
    return MethodSummary(
        success_rate=successes / n if n else 0.0,
        successes=successes,
        episodes=n,
        mean_max_reward=float(np.mean([r.max_reward for r in results])) if n else 0.0,
        max_rewards=[r.max_reward for r in results],
        failures={r.episode: r.reason for r in results if r.reason},
    )


def report_dict(rate_in: float, rate_out: float, summaries: dict[str, MethodSummary]) -> dict[str, Any]:
    """The JSON shape: ``{"rate_in", "rate_out", "results": {METHOD: {success_rate, successes, ...}}}``."""
    return {"rate_in": rate_in, "rate_out": rate_out, "results": {m: asdict(s) for m, s in summaries.items()}}


def format_table(rate_in: float, rate_out: float, summaries: dict[str, MethodSummary]) -> str:
    """A readable table; the ``vs replay`` column is each success rate over replay's."""
    reference = summaries.get(REPLAY)
    lines = [
        f"input {rate_in:g} Hz -> output {rate_out:g} Hz",
        f"{'method':<18} {'success':>9} {'rate':>7} {'vs replay':>10} {'mean max reward':>16}",
    ]
    for method, s in summaries.items():
        ratio = f"{s.success_rate / reference.success_rate:.2f}" if reference and reference.success_rate else "-"
        label = method if method == REPLAY else f"{method} @{rate_in:g}"
        counts = f"{s.successes:>4}/{s.episodes:<4}"
        lines.append(f"{label:<18} {counts} {s.success_rate:>7.0%} {ratio:>10} {s.mean_max_reward:>16.2f}")
    return "\n".join(lines)
