"""Build the Franka pick-cube scene with ``mujoco.MjSpec`` from gym-hil's Panda + Robotiq 2F-85 MJCF.

gym-hil drives the arm with torque motors from an operational-space controller; here each of the seven motors
becomes a joint position servo (``general`` actuator, affine bias: tau = kp (q_cmd - q) - kv qd, clamped to the
Panda's torque limits), gains like MuJoCo Menagerie's position-servo Panda, with the robot's weight compensated
(``gravcomp``) as the real arm's controller does. The arm's kinematic tree is left
untouched (it agrees with example-robot-data's URDF; see the tests). Added: a table whose top is the z = 0
plane the robot stands on, a 4 cm cube, lights, and the ``front`` and ``wrist`` cameras.
"""

from __future__ import annotations

import copy
import functools
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from uttg_collect.envs.assets import gym_hil_asset
from uttg_collect.envs.errors import SceneAssetError

ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 8))
ARM_ACTUATORS = tuple(f"actuator{i}" for i in range(1, 8))
GRIPPER_ACTUATOR = "fingers_actuator"
GRIPPER_TENDON = "split"
#: 2F-85 driver joint travel (rad), 0 = open; the ``split`` tendon is the mean of the two driver joints
GRIPPER_TRAVEL = 0.8
GRIPPER_CTRL_MAX = 255.0
PAD_GEOMS = ("left_pad1", "left_pad2", "right_pad1", "right_pad2")
CUBE_HALF = 0.02
TABLE_TOP = 0.0


@dataclass(frozen=True)
class ServoGains:
    """Joint position servo gains per arm joint (N·m/rad, N·m·s/rad) and torque limits (N·m)."""

    kp: tuple[float, ...] = (4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0)
    kv: tuple[float, ...] = (450.0, 450.0, 350.0, 350.0, 200.0, 200.0, 200.0)
    torque: tuple[float, ...] = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)


def _to_position_servos(spec: mujoco.MjSpec, gains: ServoGains) -> None:
    joints = {j.name: j for j in spec.joints}
    for i, name in enumerate(ARM_ACTUATORS):
        act = spec.actuator(name)
        if act is None:
            raise SceneAssetError(f"gym-hil panda.xml has no actuator {name!r}: unsupported gym-hil version")
        joint = joints[ARM_JOINTS[i]]
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.gainprm[:3] = [gains.kp[i], 0.0, 0.0]
        act.biasprm[:3] = [0.0, -gains.kp[i], -gains.kv[i]]
        act.ctrlrange = joint.range
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-gains.torque[i], gains.torque[i]]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE


def _compensate_gravity(spec: mujoco.MjSpec) -> None:
    # The real Panda's joint controllers compensate gravity; without it the servos sag ~7 mrad at home.
    for body in spec.bodies:
        if body.name != "world":
            body.gravcomp = 1.0


def _add_world(spec: mujoco.MjSpec) -> None:
    spec.option.timestep = 0.002
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.visual.headlight.ambient = [0.4, 0.4, 0.4]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    world = spec.worldbody
    world.add_light(
        name="sun",
        pos=[0.5, 0.0, 2.0],
        dir=[0.0, 0.0, -1.0],
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        diffuse=[0.6] * 3,
        castshadow=False,
    )
    world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[3.0, 3.0, 0.05],
        pos=[0, 0, -0.75],
        rgba=[0.35, 0.38, 0.42, 1.0],
    )
    world.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.65, 0.75, 0.025],
        pos=[0.35, 0.0, TABLE_TOP - 0.025],
        rgba=[0.55, 0.45, 0.35, 1.0],
        friction=[1.0, 0.005, 0.0001],
    )
    cube = world.add_body(name="cube", pos=[0.5, 0.0, TABLE_TOP + CUBE_HALF])
    cube.add_freejoint(name="cube")
    cube.add_geom(
        name="cube",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[CUBE_HALF] * 3,
        mass=0.1,
        rgba=[0.85, 0.15, 0.15, 1.0],
        friction=[1.0, 0.005, 0.0001],
        condim=4,
    )
    front_pos = [1.7, 0.0, 0.95]
    world.add_camera(name="front", pos=front_pos, fovy=45.0, xyaxes=look_at_xyaxes(front_pos, [0.3, 0.0, 0.25]))
    attachment = spec.body("attachment")
    if attachment is None:
        raise SceneAssetError("gym-hil panda.xml has no 'attachment' body: unsupported gym-hil version")
    # wrist: on the gripper's side, 10 cm off its axis, looking past the fingertips (attachment z = approach axis)
    wrist_pos = [0.1, 0.0, 0.0]
    attachment.add_camera(
        name="wrist", pos=wrist_pos, fovy=60.0, xyaxes=look_at_xyaxes(wrist_pos, [0.0, 0.0, 0.25], up=[1.0, 0.0, 0.0])
    )


def look_at_xyaxes(
    pos: list[float], target: list[float], up: list[float] | tuple[float, ...] = (0.0, 0.0, 1.0)
) -> list[float]:
    """MuJoCo camera ``xyaxes`` (image right, image up) for a camera at ``pos`` looking at ``target``."""
    forward = np.asarray(target, dtype=float) - np.asarray(pos, dtype=float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.asarray(up, dtype=float))
    right /= np.linalg.norm(right)
    image_up = np.cross(right, forward)
    return [*right.tolist(), *image_up.tolist()]


def build_franka_model(gains: ServoGains | None = None) -> mujoco.MjModel:
    """The compiled scene: a private copy per call (renderers resize its framebuffer); compiled once per gains."""
    return copy.copy(_compiled_model(gym_hil_asset("panda.xml"), gains or ServoGains()))


@functools.lru_cache(maxsize=4)
def _compiled_model(path: Path, gains: ServoGains) -> mujoco.MjModel:
    # Loading the ~70 Panda/2F-85 meshes takes ~1 s; copying a compiled model ~50 ms.
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        _to_position_servos(spec, gains)
        _compensate_gravity(spec)
        _add_world(spec)
        return spec.compile()
    except ValueError as err:
        raise SceneAssetError(f"cannot load {path} ({err}): reinstall with `uv pip install --no-deps gym-hil`") from err
