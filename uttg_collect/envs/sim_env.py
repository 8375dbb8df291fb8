"""The shared shape of the MuJoCo task envs: a command held between output ticks, physics at its own step.

A driver updates the joint-position command at its own output rate and advances the simulated clock:

    obs = env.reset(seed=3)
    for k in range(n):                       # output ticks at k / rate_out
        env.set_command(q_k)                 # applied from the first physics step starting at or after t_k
        status = env.advance_to((k + 1) / rate_out)

Physics step ``k`` spans ``[k*dt, (k+1)*dt)``; ``advance_to(t)`` runs every step that starts before ``t``. The
task reward is evaluated on a fixed grid (``reward_period``, 20 ms = gym-aloha's control period) so scores do
not depend on the command rate. Steps are taken as ``mj_step2 … mj_step1`` (dm_control's order) so contacts,
site poses and sensors always describe the current state, as gym-aloha's reward sees them.
"""

from __future__ import annotations

import logging
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from uttg_collect.envs.errors import EpisodeEndedError, InvalidActionError
from uttg_collect.envs.rendering import CameraRig, RenderConfig, resolve_cameras

logger = logging.getLogger(__name__)

#: MuJoCo warnings that mean the state is garbage (MuJoCo even resets the data on a bad qacc)
UNSTABLE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
)


@dataclass
class Observation:
    """Robot state in the action layout (normalized grippers), plus the requested camera images."""

    time: float
    qpos: np.ndarray  # (A,)
    qvel: np.ndarray  # (A,)
    images: dict[str, np.ndarray] = field(default_factory=dict)  # name -> (H, W, 3) uint8


@dataclass
class EpisodeStatus:
    """What a driver checks after each ``advance``: score so far and whether the episode can go on."""

    time: float
    reward: float
    max_reward: float
    success: bool
    done: bool
    reason: str | None
    clipped_commands: int
    clipped_values: int


class MujocoTaskEnv(ABC):
    """Joint-position-controlled MuJoCo scene with a staged task reward; subclasses define robot and task."""

    #: reward level that counts as task success
    success_reward: float = 4.0
    #: physics time step the task was tuned with (seconds)
    expected_timestep: float = 0.002

    def __init__(
        self,
        model: mujoco.MjModel,
        cameras: Sequence[str] | None = None,
        render: RenderConfig | None = None,
        reward_period: float = 0.02,
    ) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.dt = float(model.opt.timestep)
        if not math.isclose(self.dt, self.expected_timestep, rel_tol=1e-9):
            logger.warning("physics step is %.4f s, the task was tuned with %.4f s", self.dt, self.expected_timestep)
        self.reward_stride = max(1, round(reward_period / self.dt))
        self._rig = CameraRig(model, resolve_cameras(cameras), render) if cameras else None
        self._step_index = 0
        self._command = np.asarray(self.home_action, dtype=float).copy()
        self._reset_counters()
        self._scene: dict[str, Any] = {}
        self._was_reset = False

    # ------------------------------------------------------------------ robot/task definition (subclasses)
    @property
    @abstractmethod
    def action_names(self) -> tuple[str, ...]: ...

    @property
    @abstractmethod
    def action_lower(self) -> np.ndarray: ...

    @property
    @abstractmethod
    def action_upper(self) -> np.ndarray: ...

    @property
    @abstractmethod
    def home_action(self) -> np.ndarray:
        """The robot's reset pose in the action layout (what a follower should be reset to)."""

    @abstractmethod
    def _action_to_ctrl(self, action: np.ndarray) -> np.ndarray:
        """Map a (clipped) action to the full ``data.ctrl`` vector."""

    @abstractmethod
    def _robot_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and velocities in the action layout."""

    @abstractmethod
    def _reset_scene(self, seed: int, poses: Mapping[str, np.ndarray | Sequence[float] | None]) -> dict[str, Any]:
        """Write robot and object initial state into ``self.data`` (after ``mj_resetData``); return the scene dict."""

    @abstractmethod
    def _compute_reward(self) -> float:
        """Task reward of the current state (contacts are up to date)."""

    @abstractmethod
    def object_state(self) -> np.ndarray:
        """Free-joint poses of the task objects, ``(K*7,)`` as x, y, z, qw, qx, qy, qz each."""

    # ------------------------------------------------------------------ episode
    @property
    def action_dim(self) -> int:
        return len(self.action_names)

    @property
    def time(self) -> float:
        return self._step_index * self.dt

    @property
    def cameras(self) -> tuple[str, ...]:
        return self._rig.cameras if self._rig else ()

    def _reset_counters(self) -> None:
        self._reward = 0.0
        self._max_reward = 0.0
        self._done = False
        self._reason: str | None = None
        self._clipped_commands = 0
        self._clipped_values = 0
        self._warning_baseline = [0] * len(UNSTABLE_WARNINGS)

    #: ``reset(seed=None, <object>_pose=None, ..., render=True) -> Observation``: a new episode, the objects
    #: at the given poses or drawn from ``seed``; each task names its objects (see the subclasses)
    reset: Callable[..., Observation]

    def _reset(
        self, seed: int | None, poses: Mapping[str, np.ndarray | Sequence[float] | None], render: bool
    ) -> Observation:
        self._was_reset = False  # stays so if the scene below is refused
        if seed is None:
            seed = int(np.random.SeedSequence().generate_state(1)[0] & 0x7FFFFFFF)
        mujoco.mj_resetData(self.model, self.data)
        self._scene = self._reset_scene(int(seed), poses)
        self._command = np.asarray(self.home_action, dtype=float).copy()
        self.data.ctrl[:] = self._action_to_ctrl(self._command)
        mujoco.mj_forward(self.model, self.data)
        self._step_index = 0
        self._reset_counters()
        self._warning_baseline = [self.data.warning[w].number for w in UNSTABLE_WARNINGS]
        self._check_stability()
        self._was_reset = True
        return self.observe(render=render)

    def scene_state(self) -> dict[str, Any]:
        """Initial conditions of the current episode (seed, object poses): enough to replay it."""
        return {key: (value.tolist() if isinstance(value, np.ndarray) else value) for key, value in self._scene.items()}

    # ------------------------------------------------------------------ commands and stepping
    def validate_action(self, action: np.ndarray | Sequence[float]) -> np.ndarray:
        """A float copy of ``action``; raises :class:`InvalidActionError` for a wrong length or NaN/inf."""
        try:
            arr = np.asarray(action, dtype=float)
        except (TypeError, ValueError) as err:
            raise InvalidActionError(f"action is not numeric ({err}); send {self.action_dim} floats") from err
        if arr.shape != (self.action_dim,):
            raise InvalidActionError(
                f"action has shape {arr.shape}, expected ({self.action_dim},) ordered as {list(self.action_names)}"
            )
        if not np.all(np.isfinite(arr)):
            bad = [self.action_names[i] for i in np.flatnonzero(~np.isfinite(arr))]
            raise InvalidActionError(f"action has non-finite values for {bad}; the command was not applied")
        return arr.copy()

    def set_command(self, action: np.ndarray | Sequence[float]) -> int:
        """Hold ``action`` from the next physics step on; returns how many joints were clipped into limits."""
        arr = self.validate_action(action)
        clipped = np.clip(arr, self.action_lower, self.action_upper)
        n_clipped = int(np.count_nonzero(clipped != arr))
        if n_clipped:
            self._clipped_commands += 1
            self._clipped_values += n_clipped
            logger.debug("command clipped into joint limits on %d joints at t=%.3f", n_clipped, self.time)
        self._command = clipped
        self.data.ctrl[:] = self._action_to_ctrl(clipped)
        return n_clipped

    @property
    def command(self) -> np.ndarray:
        return self._command.copy()

    def advance_to(self, t_end: float) -> EpisodeStatus:
        """Run every physics step that starts before ``t_end`` with the current command."""
        if not self._was_reset:
            raise EpisodeEndedError("no episode yet: call reset() before stepping")
        if self._done:
            raise EpisodeEndedError(f"episode ended at t={self.time:.3f} s ({self._reason}); call reset() first")
        target = math.ceil(t_end / self.dt - 1e-6)
        while self._step_index < target and not self._done:
            next_tick = (self._step_index // self.reward_stride + 1) * self.reward_stride
            n = min(target, next_tick) - self._step_index
            mujoco.mj_step2(self.model, self.data)
            for _ in range(n - 1):  # one step per call: MuJoCo keeps the GIL inside a call, so other threads
                mujoco.mj_step(self.model, self.data)  # (a servo) wait at most one physics step for it
            mujoco.mj_step1(self.model, self.data)
            self._step_index += n
            self._check_stability()
            if not self._done and self._step_index % self.reward_stride == 0:
                self._reward = float(self._compute_reward())
                self._max_reward = max(self._max_reward, self._reward)
        return self.status()

    def advance(self, dt: float) -> EpisodeStatus:
        """Advance the simulated clock by ``dt`` seconds (rounded to whole physics steps)."""
        return self.advance_to(self.time + dt)

    def step_until(self, t_end: float, command: np.ndarray | Sequence[float]) -> EpisodeStatus:
        """``set_command(command)`` then ``advance_to(t_end)``."""
        self.set_command(command)
        return self.advance_to(t_end)

    def _check_stability(self) -> None:
        counts = [self.data.warning[w].number for w in UNSTABLE_WARNINGS]
        for warning, count, base in zip(UNSTABLE_WARNINGS, counts, self._warning_baseline, strict=True):
            if count > base:
                self._end(f"unstable simulation: MuJoCo warning {warning.name} at t={self.time:.3f} s")
                return
        if not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel))):
            self._end(f"unstable simulation: non-finite state at t={self.time:.3f} s")

    def _end(self, reason: str) -> None:
        self._done = True
        self._reason = reason
        logger.warning("%s: episode ended (%s)", type(self).__name__, reason)

    # ------------------------------------------------------------------ reading the state
    @property
    def reward(self) -> float:
        return self._reward

    @property
    def max_reward(self) -> float:
        return self._max_reward

    @property
    def success(self) -> bool:
        return self._max_reward >= self.success_reward

    @property
    def done(self) -> bool:
        return self._done

    def status(self) -> EpisodeStatus:
        return EpisodeStatus(
            time=self.time,
            reward=self._reward,
            max_reward=self._max_reward,
            success=self.success,
            done=self._done,
            reason=self._reason,
            clipped_commands=self._clipped_commands,
            clipped_values=self._clipped_values,
        )

    def observe(self, render: bool = True) -> Observation:
        qpos, qvel = self._robot_state()
        images = self.render() if render and self._rig else {}
        return Observation(time=self.time, qpos=qpos, qvel=qvel, images=images)

    def render(self, cameras: Sequence[str] | None = None) -> dict[str, np.ndarray]:
        """Images of the current state from the cameras chosen at construction (or a subset)."""
        if self._rig is None:
            return {}
        return self._rig.render(self.data, cameras)

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Free the renderers (GL contexts). The env can still step physics afterwards."""
        if self._rig is not None:
            self._rig.close()
            self._rig = None

    def __enter__(self) -> MujocoTaskEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
