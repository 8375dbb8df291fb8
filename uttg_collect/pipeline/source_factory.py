"""Build a :class:`~uttg_collect.sources.base.Source` from its config (the wiring sources cannot do
themselves: loading recordings, reading secrets, the leader's forward kinematics)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from uttg_collect.sources.base import Source, SourceConfigError
from uttg_collect.sources.configs import (
    LeaderSourceConfig,
    PoseStreamSourceConfig,
    ReplaySourceConfig,
    ScriptedSourceConfig,
    SourceConfig,
    WebXRSourceConfig,
)


def _transform(xyz: list[float], rpy: list[float]) -> np.ndarray:
    from uttg_collect.kinematics.pose import pose_from_xyz_rpy

    if len(xyz) != 3 or len(rpy) != 3:
        raise SourceConfigError(f"a transform needs 3 xyz and 3 rpy values, got {xyz} and {rpy}")
    return pose_from_xyz_rpy(np.asarray(xyz, dtype=float), np.asarray(rpy, dtype=float))


def read_secret(config: PoseStreamSourceConfig) -> bytes | None:
    """The pose stream's shared secret from ``secret_file`` or the ``secret_env`` variable, or None."""
    if config.secret_file:
        path = Path(config.secret_file).expanduser()
        try:
            secret = path.read_bytes().strip()
        except OSError as err:
            raise SourceConfigError(f"pose_stream: cannot read the secret file {path}: {err}") from err
        if not secret:
            raise SourceConfigError(f"pose_stream: the secret file {path} is empty")
        return secret
    value = os.environ.get(config.secret_env, "")
    return value.encode("utf-8") if value else None


def build_source(config: SourceConfig, robot_name: str) -> Source:
    """The source ``config`` describes, for the robot ``robot_name`` (needed by mappings)."""
    if isinstance(config, ScriptedSourceConfig):
        from uttg_collect.sources.scripted.operator import ScriptedSource

        return ScriptedSource(config.rate_hz, config.noise, config.latency_ms)
    if isinstance(config, ReplaySourceConfig):
        return _replay(config)
    if isinstance(config, PoseStreamSourceConfig):
        from uttg_collect.sources.pose_stream import PoseStreamSource

        return PoseStreamSource(
            config.host,
            config.port,
            config.rate_hz,
            read_secret(config),
            config.max_datagram,
            _transform(config.base_from_sender_xyz, config.base_from_sender_rpy),
            workspace_radius_m=config.workspace_radius_m,
            workspace_margin_m=config.workspace_margin_m,
            robot=robot_name,
        )
    if isinstance(config, WebXRSourceConfig):
        return _webxr(config, robot_name)
    if isinstance(config, LeaderSourceConfig):
        return _leader(config, robot_name)
    raise SourceConfigError(f"unknown source config {type(config).__name__}")


def _webxr(config: WebXRSourceConfig, robot_name: str) -> Source:
    from uttg_collect.sources.webxr.security import read_token
    from uttg_collect.sources.webxr.source import WebXRSource

    return WebXRSource(
        config.host,
        config.port,
        config.rate_hz,
        token=read_token(config.token_file) if config.token_file else None,
        tls=config.tls,
        cert_dir=config.cert_dir,
        allow_takeover=config.allow_takeover,
        scale=config.scale,
        arm=config.arm,
        operator_yaw_deg=config.operator_yaw_deg,
        workspace_margin_m=config.workspace_margin_m,
        robot=robot_name,
        max_message=config.max_message,
        show_qr=config.show_qr,
    )


def _phone(config: LeaderSourceConfig) -> Source:
    from uttg_collect.sources.phone import PhoneMapper, PhoneSource

    options = config.phone
    mapper = PhoneMapper(getattr(config.teleop, "phone_os", None), options.arm, options.scale, options.gripper_speed)
    return PhoneSource(mapper, teleop_config=config.teleop, rate_hz=config.rate_hz)


def _replay(config: ReplaySourceConfig) -> Source:
    from uttg_collect.sources.recordings import load_lerobot, load_npz
    from uttg_collect.sources.replay import ReplaySource

    if bool(config.path) == bool(config.repo_id):
        raise SourceConfigError(
            "replay: give exactly one of --source.path FILE.npz or --source.repo_id NAME [--source.root DIR]"
        )
    episodes = load_npz(config.path) if config.path else load_lerobot(str(config.repo_id), config.root)
    if config.episodes is not None:
        bad = [i for i in config.episodes if not 0 <= i < len(episodes)]
        if bad:
            raise SourceConfigError(f"replay: episodes {bad} do not exist; the recording has 0..{len(episodes) - 1}")
        episodes = [episodes[i] for i in config.episodes]
    return ReplaySource(episodes, config.rate_hz, config.delay_ms, config.jitter_ms, config.use_recorded_scene)


def _leader(config: LeaderSourceConfig, robot_name: str) -> Source:
    from uttg_collect.kinematics import load_robot
    from uttg_collect.sources.joint_map import FkMapper, JointMapper
    from uttg_collect.sources.leader import LeaderSource

    if config.teleop is None:
        raise SourceConfigError(
            "leader: set the teleoperator as in LeRobot, e.g. --source.teleop.type=so101_leader "
            "--source.teleop.port=/dev/ttyACM0 --source.teleop.id=my_leader"
        )
    if config.teleop.type == "phone":
        return _phone(config)
    if config.mapping == "joints":
        follower = load_robot(robot_name)
        mapper: JointMapper | FkMapper = JointMapper(config.joint_map, follower.action_names, follower.home_action)
    elif config.mapping == "fk":
        if not config.leader_robot:
            raise SourceConfigError("leader: mapping=fk needs --source.leader_robot (a robot parameter file)")
        if config.anchor not in ("relative", "absolute"):
            raise SourceConfigError(f"leader: anchor must be 'relative' or 'absolute', got {config.anchor!r}")
        from uttg_collect.kinematics.fk import ForwardKinematics

        leader = load_robot(config.leader_robot)
        joints = JointMapper(config.joint_map, leader.action_names, leader.home_action)
        mapper = FkMapper(
            joints,
            ForwardKinematics(leader).from_action,
            leader.gripper_indices,
            _transform(config.base_from_leader_xyz, config.base_from_leader_rpy),
            anchored=config.anchor == "relative",
        )
    else:
        raise SourceConfigError(f"leader: mapping must be 'joints' or 'fk', got {config.mapping!r}")
    return LeaderSource(mapper, teleop_config=config.teleop, rate_hz=config.rate_hz, calibrate=config.calibrate)
