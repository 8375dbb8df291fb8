"""The scripted source: a virtual operator streaming TCP pose targets at 20–30 Hz, like a hand tracker would.

It runs a task script (phases of Cartesian keyframes computed from the scene when each phase starts), samples
it at the input rate with human-like noise (:mod:`noise`), and lets the pipeline do the rest (IK, UTTG, sim).
Deterministic for a given episode seed, on either clock.
"""

from __future__ import annotations

import logging
from abc import ABC, abstractmethod

import numpy as np

from uttg_collect.sources.base import EpisodeContext, Sample, SceneView, Source, SourceConfigError, SourceContext
from uttg_collect.sources.scripted.motion import Keyframe, Phase, blend, min_jerk
from uttg_collect.sources.scripted.noise import HumanNoise, NoiseConfig

logger = logging.getLogger(__name__)

#: how long the operator waits at most for the robot to arrive before moving on [s]
WAIT_TIMEOUT_S = 3.0
#: "arrived": every measured TCP within this of its goal
ARRIVED_POS_M = 0.015
ARRIVED_ROT_RAD = np.radians(10.0)
#: "gripper done": at its goal, or stopped (blocked by the object) after moving this far toward it
GRIP_AT_GOAL = 0.08
GRIP_MOVED = 0.2
GRIP_STILL = 0.01
GRIP_STILL_SAMPLES = 4


class Script(ABC):
    """A task solution as phases; ``env_names`` are the envs it solves."""

    env_names: tuple[str, ...] = ()
    #: end effectors and grippers the script drives (checked against the robot)
    num_end_effectors: int = 1
    num_grippers: int = 1

    @abstractmethod
    def phases(self) -> list[Phase]:
        """The phases in order; each goal is evaluated when its phase starts."""


def find_script(env_name: str) -> Script:
    """The script solving ``env_name``; ``SourceConfigError`` lists the supported envs otherwise."""
    from uttg_collect.sources.scripted.aloha_transfer import AlohaTransferScript
    from uttg_collect.sources.scripted.franka_pick import FrankaPickScript

    scripts: list[Script] = [AlohaTransferScript(), FrankaPickScript()]
    for script in scripts:
        if env_name in script.env_names:
            return script
    known = sorted(name for s in scripts for name in s.env_names)
    raise SourceConfigError(
        f"the scripted operator has no script for env {env_name!r}; it solves {known}. "
        "Use --source.type replay|pose_stream|leader for other tasks."
    )


class ScriptedSource(Source):
    """Virtual operator (see module docstring); ``kind = "poses"``."""

    name = "scripted"
    kind = "poses"

    def __init__(self, rate_hz: float = 25.0, noise: NoiseConfig | None = None, latency_ms: float = 0.0) -> None:
        super().__init__()
        if not 1.0 <= rate_hz <= 200.0:
            raise SourceConfigError(f"scripted rate_hz must be in 1..200 Hz, got {rate_hz}")
        if latency_ms < 0:
            raise SourceConfigError(f"scripted latency_ms must be >= 0, got {latency_ms}")
        self.rate_hz = float(rate_hz)
        self.noise_config = noise or NoiseConfig()
        self.latency_s = latency_ms * 1e-3
        self.script: Script | None = None

    @property
    def nominal_rate(self) -> float:
        return self.rate_hz

    def open(self, context: SourceContext) -> None:
        super().open(context)
        self.script = find_script(context.env_name)
        wanted = (self.script.num_end_effectors, self.script.num_grippers)
        if (context.num_end_effectors, context.num_grippers) != wanted:
            raise SourceConfigError(
                f"script {type(self.script).__name__} drives {self.script.num_end_effectors} end effector(s) and "
                f"{self.script.num_grippers} gripper(s); the robot has {context.num_end_effectors} and "
                f"{context.num_grippers}: use the robot the env was built for"
            )

    def start_episode(self, episode: EpisodeContext) -> None:
        assert self.script is not None, "open() first"
        self._scene: SceneView = episode.scene
        rng = np.random.default_rng([int(episode.seed) & 0xFFFFFFFF, 0x5C417ED])
        self._noise = HumanNoise(self.noise_config, self.script.num_end_effectors, rng)
        grippers = np.asarray(episode.scene.measured_action())[list(self.context.gripper_indices)]
        self._current = Keyframe(np.array(episode.scene.tcp_poses(), dtype=float), np.clip(grippers, 0.0, 1.0))
        self._phases = list(self.script.phases())
        self._phase_index = -1
        self._phase_end = 0.0
        self._sample_index = 0
        self._done = False
        self._next_stamp = 0.0
        self._waited = False
        self._grips: list[np.ndarray] = [grippers]
        self._begin_next_phase(0.0)
        self.stats = {"samples": 0, "waited_ms": 0}

    def _begin_next_phase(self, t: float) -> None:
        if self._phase_index >= 0:
            self._current = self._goal
        self._phase_index += 1
        if self._phase_index >= len(self._phases):
            self._done = True
            return
        phase = self._phases[self._phase_index]
        self._goal: Keyframe = phase.goal(self._scene, self._current)
        self._grip_start = self._grips[-1] if self._grips else self._current.gripper
        self._phase_start = t
        self._phase_end = t + phase.duration * self._noise.pace()
        logger.debug("scripted: phase %s from t=%.2f to %.2f", phase.name, t, self._phase_end)

    def _arrived(self, wait: str) -> bool:
        if wait == "pose":
            measured = np.asarray(self._scene.tcp_poses(), dtype=float)
            for actual, goal in zip(measured, self._goal.poses, strict=True):
                if np.linalg.norm(actual[:3, 3] - goal[:3, 3]) > ARRIVED_POS_M:
                    return False
                cos = (np.trace(actual[:3, :3].T @ goal[:3, :3]) - 1.0) / 2.0
                if np.arccos(np.clip(cos, -1.0, 1.0)) > ARRIVED_ROT_RAD:
                    return False
            return True
        if wait == "grip":
            recent = self._grips[-GRIP_STILL_SAMPLES:]
            now, goal = recent[-1], self._goal.gripper
            still = len(recent) == GRIP_STILL_SAMPLES and np.ptp(np.stack(recent), axis=0) < GRIP_STILL
            moved = np.abs(now - goal) < np.abs(self._grip_start - goal) - GRIP_MOVED
            return bool(np.all((np.abs(now - goal) < GRIP_AT_GOAL) | (still & moved)))
        return True

    def _keyframe_at(self, t: float) -> Keyframe:
        while not self._done and t >= self._phase_end:
            wait = self._phases[self._phase_index].wait
            if wait and t - self._phase_end < WAIT_TIMEOUT_S and not self._arrived(wait):
                if not self._waited:
                    self._wait_started = t
                self._waited = True
                return self._goal  # hold the goal until the robot gets there
            if self._waited:
                self.count("waited_ms", int(1e3 * (t - self._wait_started)))
            start = t if self._waited else self._phase_end
            self._waited = False
            self._begin_next_phase(start)
        if self._done:
            return self._current
        s = (t - self._phase_start) / max(self._phase_end - self._phase_start, 1e-9)
        return blend(self._current, self._goal, min_jerk(s))

    def poll(self, now: float) -> list[Sample]:
        out: list[Sample] = []
        while not self._done and self._next_stamp + self.latency_s <= now + 1e-9:
            t = self._next_stamp
            self._grips = [
                *self._grips[-GRIP_STILL_SAMPLES + 1 :],
                np.asarray(self._scene.measured_action())[list(self.context.gripper_indices)],
            ]
            frame = self._keyframe_at(t)
            poses = self._noise.perturb(t, frame.poses)
            out.append(
                Sample(
                    t=t,
                    t_arrival=t + self.latency_s,
                    poses=poses,
                    gripper=np.clip(frame.gripper, 0, 1),
                    seq=self._sample_index,
                )
            )
            self._sample_index += 1
            nominal = self._sample_index / self.rate_hz
            self._next_stamp = max(t + 0.2 / self.rate_hz, nominal + self._noise.stamp_jitter())
        self.count("samples", len(out))
        return out

    def next_time(self) -> float:
        return self._next_stamp + self.latency_s

    def finished(self) -> bool:
        return self._done

    def describe(self) -> dict:
        info = super().describe()
        info.update(
            script=type(self.script).__name__ if self.script else None,
            latency_ms=self.latency_s * 1e3,
            noise=dict(vars(self.noise_config)),
        )
        return info
