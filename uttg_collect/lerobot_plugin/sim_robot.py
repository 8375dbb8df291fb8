"""A uttg MuJoCo env as a LeRobot ``Robot``, lock-stepped to the caller's loop (see ``config_sim_robot``).

- ``observation_features``: one ``float`` per joint (the action names, grippers normalized 0..1, as in
  ``uttg-record`` datasets and the ``lerobot/aloha_sim_*`` ones) and ``(H, W, 3)`` per camera; both are
  known before ``connect()``, as lerobot-record needs to build the dataset schema.
- ``send_action``: exactly ``1/fps`` simulated seconds, the command interpolated at ``rate_out`` inside the
  step (:mod:`sim_stepping`). Values may be floats, numpy scalars or 0-d tensors (lerobot-replay's); keys
  may carry LeRobot's ``.pos`` suffix. With ``--robot.joint_suffix=.pos`` the features themselves carry it
  (lerobot-rollout hands a policy only ``.pos`` joint features).
- ``connect()`` resets to the configured episode's scene; lerobot-record's episode announcements reset the
  next episodes (:mod:`episode_announcements`).
- Cameras render on a worker thread, each observation's images started as soon as the ``send_action``
  that determines them returns (:mod:`render_ahead`): exactly the synchronous images, overlapped with the
  caller's own work.
- The robot registers in a :class:`~uttg_collect.lerobot_plugin.registry.SimRobotRegistry` and publishes a
  :class:`~uttg_collect.lerobot_plugin.registry.SceneSnapshot` after each reset and step: that is all the
  ``uttg`` teleoperator sees of it.

MuJoCo and the GL context are created in ``connect()``, never at import or construction.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Mapping
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from lerobot.robots.robot import Robot
from lerobot.utils.errors import DeviceAlreadyConnectedError, DeviceNotConnectedError

from uttg_collect.lerobot_plugin.config_sim_robot import UttgSimRobotConfig
from uttg_collect.lerobot_plugin.config_uttg_mujoco import UttgMujocoCameraConfig
from uttg_collect.lerobot_plugin.episode_announcements import EpisodeAnnouncements
from uttg_collect.lerobot_plugin.errors import PluginConfigError, UttgPluginError
from uttg_collect.lerobot_plugin.registry import SIM_ROBOTS, SceneProvider, SceneSnapshot, SimRobotRegistry
from uttg_collect.lerobot_plugin.render_ahead import RenderAhead
from uttg_collect.lerobot_plugin.sim_stepping import LoopRateMonitor, step_interpolated, substeps_for

logger = logging.getLogger(__name__)


def _image_size(key: str, camera: UttgMujocoCameraConfig) -> tuple[int, int]:
    """``(height, width)`` of a camera's images (the config allows None, which LeRobot cannot size)."""
    if camera.height is None or camera.width is None:
        raise PluginConfigError(f"camera {key!r}: give its width and height (got {camera.width} x {camera.height})")
    return int(camera.height), int(camera.width)


class UttgSimRobot(Robot):
    """Base of ``UttgSimAloha`` / ``UttgSimFranka``; subclasses name the kinematic model and the env."""

    config_class = UttgSimRobotConfig
    name = "uttg_sim"
    #: kinematic model (``uttg_collect.kinematics.load_robot`` name) whose action layout the env uses
    robot_model: str = ""
    #: start rendering the next observation when send_action returns (False: render when it is asked for)
    render_ahead: bool = True

    def __init__(self, config: UttgSimRobotConfig, registry: SimRobotRegistry = SIM_ROBOTS) -> None:
        super().__init__(config)
        self.config = config
        wrong = {k: type(c).__name__ for k, c in config.cameras.items() if not isinstance(c, UttgMujocoCameraConfig)}
        if wrong:
            raise PluginConfigError(
                f"cameras {wrong} are not simulated: a uttg sim robot renders its cameras in MuJoCo, give them "
                "'type: uttg_mujoco' (e.g. --robot.cameras='{top: {type: uttg_mujoco, width: 128, height: 96}}')"
            )
        #: camera key -> config (lerobot-record sizes its image writers with len(robot.cameras))
        self.cameras: dict[str, UttgMujocoCameraConfig] = dict(config.cameras)
        self._registry = registry
        self._lock = threading.Lock()
        self._env: Any = None
        self._cameras: RenderAhead | None = None  # owns the CameraRigs on its worker thread
        self._state = 0  # version of the MjData state: bumped by every step and reset
        self._observed = False  # get_observation was called since the last send_action
        self._episode = config.episode
        self._resets = 0
        self._steps = 0
        self._fresh = False
        self._pending_episode: int | None = None
        self._snapshot: SceneSnapshot | None = None
        self._provider: SceneProvider | None = None
        self._announcements: EpisodeAnnouncements | None = None
        self._substeps = substeps_for(config.fps, config.rate_out)
        self._rate = LoopRateMonitor(config.fps)
        registry.register(config.id, self)

    # ------------------------------------------------------------------ description (no MuJoCo needed)
    @property
    def env_name(self) -> str:
        raise NotImplementedError

    def _env_kwargs(self) -> dict[str, Any]:
        return {}

    @cached_property
    def _kinematics(self) -> Any:
        from uttg_collect.kinematics import load_robot

        return load_robot(self.robot_model)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(self._kinematics.action_names)

    @property
    def action_keys(self) -> tuple[str, ...]:
        """The joint names plus ``--robot.joint_suffix`` (the keys of actions and joint observations)."""
        return tuple(f"{name}{self.config.joint_suffix}" for name in self.joint_names)

    @property
    def home_action(self) -> np.ndarray:
        if self._env is not None:
            return np.asarray(self._env.home_action, dtype=float)
        return np.asarray(self._kinematics.home_action, dtype=float)

    @property
    def action_features(self) -> dict[str, type]:
        return {key: float for key in self.action_keys}

    @property
    def observation_features(self) -> dict[str, type | tuple[int, int, int]]:
        features: dict[str, type | tuple[int, int, int]] = dict(self.action_features)
        for key, camera in self.cameras.items():
            features[key] = (*_image_size(key, camera), 3)
        return features

    @property
    def is_connected(self) -> bool:
        return self._env is not None

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        """Nothing to calibrate in simulation."""

    def configure(self) -> None:
        """Nothing to configure in simulation."""

    # ------------------------------------------------------------------ life cycle
    def connect(self, calibrate: bool = True) -> None:
        if self.is_connected:
            raise DeviceAlreadyConnectedError(f"{self} is already connected")
        from uttg_collect.envs import make_env

        self._registry.register(self.config.id, self)  # refuses a second connected robot with this id
        env = make_env(self.env_name, **self._env_kwargs())
        try:
            if tuple(env.action_names) != self.joint_names:
                raise UttgPluginError(
                    f"env {self.env_name} has actions {list(env.action_names)} but model {self.robot_model!r} has "
                    f"{list(self.joint_names)}: the packaged robot parameter file and the scene disagree"
                )
            if self.cameras:
                self._cameras = RenderAhead(lambda: self._make_cameras(env))
        except BaseException:
            env.close()
            raise
        self._env = env
        self._reset_scene(self.config.episode)
        if self.config.reset_per_episode:
            self._announcements = EpisodeAnnouncements(self._announce)
            self._announcements.install()
        logger.info(
            "%s connected: %s, %g fps (1/%g s simulated per send_action), command at %g Hz, cameras %s",
            self.name,
            self.env_name,
            self.config.fps,
            self.config.fps,
            self.config.fps * self._substeps,
            list(self.cameras) or "none",
        )

    def _make_cameras(self, env: Any) -> dict[str, tuple[Any, str]]:
        """One ``CameraRig`` per distinct image size / geom-group set (a rig renders one size)."""
        from uttg_collect.envs.rendering import CameraRig, RenderConfig

        groups: dict[RenderConfig, list[str]] = {}
        wanted: dict[str, tuple[RenderConfig, str]] = {}
        for key, camera in self.cameras.items():
            height, width = _image_size(key, camera)
            render = RenderConfig(
                width=width, height=height, geom_groups=tuple(camera.geom_groups) if camera.geom_groups else None
            )
            name = camera.camera_name or key
            wanted[key] = (render, name)
            if name not in groups.setdefault(render, []):
                groups[render].append(name)
        rigs: dict[RenderConfig, Any] = {}
        try:
            for render, names in groups.items():
                rigs[render] = CameraRig(env.model, names, render)
        except BaseException:
            for rig in rigs.values():
                rig.close()
            raise
        return {key: (rigs[render], name) for key, (render, name) in wanted.items()}

    def disconnect(self) -> None:
        if not self.is_connected:
            raise DeviceNotConnectedError(f"{self} is not connected")
        if self._announcements is not None:
            self._announcements.remove()
            self._announcements = None
        cameras, self._cameras = self._cameras, None
        if cameras is not None:
            cameras.close()
        env, self._env = self._env, None
        env.close()
        with self._lock:
            self._snapshot = None
        logger.info("%s disconnected after %d steps of episode %d", self.name, self._steps, self._episode)

    # ------------------------------------------------------------------ episodes
    def _announce(self, episode: int) -> None:
        self._pending_episode = episode  # applied on the control thread before the episode's first frame

    def _apply_pending_reset(self) -> None:
        episode, self._pending_episode = self._pending_episode, None
        if episode is not None and not (self._fresh and episode == self._episode):
            self._reset_scene(episode)

    def _scene_poses(self, episode: int) -> dict[str, np.ndarray]:
        if self._provider is not None:
            poses = self._provider(episode)
            if poses:
                return {k: np.asarray(v, dtype=float) for k, v in poses.items()}
        if self.config.scene_from:
            return _recorded_scene(Path(self.config.scene_from).expanduser(), episode)
        return {}

    def _before_write(self) -> None:
        """The MjData is about to change: wait for a render reading it, and outdate any render of it."""
        if self._cameras is not None:
            self._cameras.settle()
        self._state += 1

    def _reset_scene(self, episode: int) -> None:
        poses = self._scene_poses(episode)
        self._before_write()
        self._env.reset(seed=self.config.seed + episode, render=False, **poses)
        self._episode = episode
        self._resets += 1
        self._steps = 0
        self._fresh = True
        self._publish()
        logger.info("%s: episode %d starts from scene %s", self.name, episode, self._env.scene_state())

    def set_scene_provider(self, provider: SceneProvider | None) -> None:
        """Initial object poses per episode from the teleoperator's source (a replay's recorded scenes)."""
        self._provider = provider
        if provider is not None and self.is_connected and self._fresh and provider(self._episode):
            self._reset_scene(self._episode)

    def _publish(self) -> None:
        env = self._env
        snapshot = SceneSnapshot(
            episode=self._episode,
            time=self._steps / self.config.fps,
            measured=env.observe(render=False).qpos.copy(),
            objects=np.asarray(env.object_state(), dtype=float).copy(),
            scene=env.scene_state(),
            resets=self._resets,
        )
        with self._lock:
            self._snapshot = snapshot

    def snapshot(self) -> SceneSnapshot:
        with self._lock:
            snapshot = self._snapshot
        if snapshot is None:
            raise DeviceNotConnectedError(f"{self} is not connected: no scene to look at yet")
        return snapshot

    # ------------------------------------------------------------------ control
    def _require_connected(self) -> Any:
        if self._env is None:
            raise DeviceNotConnectedError(f"{self} is not connected; call connect() first")
        return self._env

    def get_observation(self) -> dict[str, Any]:
        env = self._require_connected()
        self._apply_pending_reset()
        qpos = env.observe(render=False).qpos
        obs: dict[str, Any] = {key: float(value) for key, value in zip(self.action_keys, qpos, strict=True)}
        if self._cameras is not None:
            obs.update(self._cameras.images(env.data, self._state))
        self._observed = True
        return obs

    def send_action(self, action: Mapping[str, Any]) -> dict[str, float]:
        env = self._require_connected()
        self._apply_pending_reset()
        goal = self._action_vector(action)
        self._before_write()
        self._steps += 1
        try:
            status = step_interpolated(env, goal, self._steps / self.config.fps, self._substeps)
        except RuntimeError as err:  # EpisodeEndedError: the physics blew up earlier in this episode
            raise UttgPluginError(
                f"{self.name}: the simulation cannot go on ({err}); reconnect the robot to start a new episode"
            ) from err
        self._fresh = False
        self._publish()
        if self._cameras is not None and self.render_ahead and self._observed:
            self._cameras.start(env.data, self._state)  # the next observation's images (nothing moves until then)
        self._observed = False
        warning = self._rate.tick()
        if warning:
            logger.warning(warning)
        if status is not None and status.done:
            logger.error("%s: %s", self.name, status.reason)
        return {key: float(value) for key, value in zip(self.action_keys, env.command, strict=True)}

    def _action_vector(self, action: Mapping[str, Any]) -> np.ndarray:
        values = []
        missing = []
        for key, name in zip(self.action_keys, self.joint_names, strict=True):
            value = next((action[k] for k in (key, name, f"{name}.pos") if k in action), None)
            if value is None:
                missing.append(key)
                continue
            values.append(float(value.item() if hasattr(value, "item") else value))
        if missing:
            raise PluginConfigError(
                f"{self.name}: action has no value for {missing}; it needs every key of action_features "
                f"{list(self.action_keys)} (got {sorted(action)})"
            )
        return np.asarray(values, dtype=float)

    @property
    def sim_time(self) -> float:
        """Simulated seconds since the current episode's scene reset: exactly ``steps / fps`` (the physics has
        run every physics step that starts before it)."""
        self._require_connected()
        return self._steps / self.config.fps

    @property
    def episode(self) -> int:
        return self._episode


def _recorded_scene(root: Path, episode: int) -> dict[str, np.ndarray]:
    """Object poses ``uttg-record`` stored for ``episode`` of the dataset at ``root``."""
    from uttg_collect.dataset.episode_store import list_episode_records, load_episode_record

    try:
        scene = load_episode_record(root, episode).meta.get("scene", {})
    except FileNotFoundError as err:
        raise PluginConfigError(
            f"--robot.scene_from={root}: {err}; recorded episodes: {list_episode_records(root) or 'none'}"
        ) from err
    return {k: np.asarray(v, dtype=float) for k, v in scene.items() if k.endswith("_pose")}
