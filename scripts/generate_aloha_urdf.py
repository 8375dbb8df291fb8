"""Generate the bimanual ALOHA (2 x ViperX 300 6DOF) URDF from the gym-aloha MJCF's numbers.

No URDF of the ALOHA sim ships on PyPI, and the project may not copy one from another repository, so we
author it: MuJoCo compiles gym-aloha's ``bimanual_viperx_transfer_cube.xml`` and we write every body of the
two arm subtrees as a URDF link (body pose -> joint origin, hinge/slide -> revolute/prismatic with the MJCF
axis and range, inertials as compiled), with visual meshes referencing gym-aloha's STLs through
``package://gym_aloha/assets/...`` (resolved at run time by ``uttg_collect.kinematics.package_paths``).

Velocity/effort limits are not in the MJCF: velocity is pi rad/s for every arm joint (Interbotix's
published ViperX value, Dynamixel velocity limit ~30 rpm) and 1 m/s for the finger slides; efforts are the
Interbotix per-joint values. ``right_finger`` is declared a mimic of ``left_finger`` (multiplier -1), as
gym-aloha commands them. Link and joint names equal the MJCF's (``vx300s_left/waist``...), so a URDF
joint vector maps one to one onto the sim's qpos.

Usage: ``uv run python scripts/generate_aloha_urdf.py [--out uttg_collect/robots/aloha/aloha.urdf]``
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import sys
from pathlib import Path
from xml.sax.saxutils import quoteattr

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "uttg_collect" / "robots" / "aloha" / "aloha.urdf"
SCENE = "bimanual_viperx_transfer_cube.xml"
ARMS = ("vx300s_left", "vx300s_right")
VELOCITY = {"hinge": math.pi, "slide": 1.0}  # rad/s, m/s (Interbotix)
EFFORT = {
    "waist": 10.0,
    "shoulder": 20.0,
    "elbow": 15.0,
    "forearm_roll": 2.0,
    "wrist_angle": 5.0,
    "wrist_rotate": 1.0,
    "left_finger": 5.0,
    "right_finger": 5.0,
}  # N·m, N (Interbotix)


def gym_aloha_assets() -> Path:
    spec = importlib.util.find_spec("gym_aloha")
    if spec is None or not spec.submodule_search_locations:
        sys.exit("gym-aloha is not installed; run `uv sync` first")
    return Path(next(iter(spec.submodule_search_locations))) / "assets"


def num(x: float) -> str:
    """Shortest clean text for a float: snap round-off to 0, 12 significant digits."""
    x = 0.0 if abs(x) < 1e-12 else float(x)
    return f"{x:.12g}"


def vec(v: np.ndarray) -> str:
    return " ".join(num(x) for x in v)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(q, dtype=float))
    return mat.reshape(3, 3)


def rpy(rot: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw (R = Rz Ry Rx) of a rotation matrix."""
    pitch = math.atan2(-rot[2, 0], math.hypot(rot[0, 0], rot[1, 0]))
    if abs(math.cos(pitch)) < 1e-12:
        return np.array([0.0, pitch, math.atan2(-rot[0, 1], rot[1, 1])])
    return np.array([math.atan2(rot[2, 1], rot[2, 2]), pitch, math.atan2(rot[1, 0], rot[0, 0])])


def origin(pos: np.ndarray, rot: np.ndarray) -> str:
    return f'<origin xyz="{vec(pos)}" rpy="{vec(rpy(rot))}"/>'


def subtree(model: mujoco.MjModel, root: int) -> list[int]:
    """Body ids of ``root``'s subtree, parents before children."""
    out = [root]
    for b in range(root + 1, model.nbody):
        if model.body_parentid[b] in out:
            out.append(b)
    return out


def mesh_file(model: mujoco.MjModel, mesh_id: int) -> str:
    start = model.mesh_pathadr[mesh_id]
    return model.paths[start:].split(b"\x00", 1)[0].decode()


def visual_elements(model: mujoco.MjModel, body: int) -> list[str]:
    """Mesh visuals of ``body``; MuJoCo re-centres meshes, so the authored mesh frame is undone here."""
    lines = []
    for g in range(model.ngeom):
        if model.geom_bodyid[g] != body or model.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH:
            continue
        mesh = model.geom_dataid[g]
        r_geom, p_geom = quat_to_matrix(model.geom_quat[g]), model.geom_pos[g]
        r_mesh, p_mesh = quat_to_matrix(model.mesh_quat[mesh]), model.mesh_pos[mesh]
        r_file = r_geom @ r_mesh.T  # compiled geom frame = authored frame ∘ mesh offset
        p_file = p_geom - r_file @ p_mesh
        lines += [
            "    <visual>",
            f"      {origin(p_file, r_file)}",
            f'      <geometry><mesh filename="package://gym_aloha/assets/{mesh_file(model, mesh)}" '
            f'scale="{vec(model.mesh_scale[mesh])}"/></geometry>',
            "    </visual>",
        ]
    return lines


def link_element(model: mujoco.MjModel, body: int) -> list[str]:
    name = model.body(body).name
    lines = [f"  <link name={quoteattr(name)}>"]
    if model.body_mass[body] > 0:
        inertia = model.body_inertia[body]
        lines += [
            "    <inertial>",
            f"      {origin(model.body_ipos[body], quat_to_matrix(model.body_iquat[body]))}",
            f'      <mass value="{num(model.body_mass[body])}"/>',
            f'      <inertia ixx="{num(inertia[0])}" ixy="0" ixz="0" iyy="{num(inertia[1])}" iyz="0" '
            f'izz="{num(inertia[2])}"/>',
            "    </inertial>",
        ]
    lines += visual_elements(model, body)
    lines.append("  </link>")
    return lines


def joint_element(model: mujoco.MjModel, body: int) -> list[str]:
    name = model.body(body).name
    parent = model.body(model.body_parentid[body]).name
    pos, rot = model.body_pos[body], quat_to_matrix(model.body_quat[body])
    if model.body_jntnum[body] == 0:
        return [
            f'  <joint name={quoteattr(name + "_fixed")} type="fixed">',
            f"    <parent link={quoteattr(parent)}/>",
            f"    <child link={quoteattr(name)}/>",
            f"    {origin(pos, rot)}",
            "  </joint>",
        ]
    if model.body_jntnum[body] != 1:
        raise SystemExit(f"body {name} has {model.body_jntnum[body]} joints; a URDF link has one")
    j = model.body_jntadr[body]
    if np.any(np.abs(model.jnt_pos[j]) > 1e-12):
        raise SystemExit(f"joint {model.joint(j).name} has a non-zero pos; not supported by this generator")
    kind = {mujoco.mjtJoint.mjJNT_HINGE: "hinge", mujoco.mjtJoint.mjJNT_SLIDE: "slide"}[model.jnt_type[j]]
    jname = model.joint(j).name
    lower, upper = model.jnt_range[j]
    mimic = []
    if jname.endswith("/right_finger"):  # gym-aloha drives right_finger = -left_finger
        leader = quoteattr(jname.replace("/right_finger", "/left_finger"))
        mimic = [f'    <mimic joint={leader} multiplier="-1" offset="0"/>']
    return [
        f'  <joint name={quoteattr(jname)} type="{"revolute" if kind == "hinge" else "prismatic"}">',
        f"    <parent link={quoteattr(parent)}/>",
        f"    <child link={quoteattr(name)}/>",
        f"    {origin(pos, rot)}",
        f'    <axis xyz="{vec(model.jnt_axis[j])}"/>',
        f'    <limit lower="{num(lower)}" upper="{num(upper)}" velocity="{num(VELOCITY[kind])}" '
        f'effort="{num(EFFORT[jname.split("/")[-1]])}"/>',
        *mimic,
        "  </joint>",
    ]


def generate(assets: Path) -> str:
    model = mujoco.MjModel.from_xml_path(str(assets / SCENE))
    lines = [
        '<?xml version="1.0"?>',
        "<!-- GENERATED by scripts/generate_aloha_urdf.py from gym-aloha's "
        f"{SCENE} (mujoco {mujoco.__version__}); do not edit by hand, re-run the script. -->",
        "<!-- Frame 'world' is the MJCF world frame; joint limits are the MJCF ranges, velocity pi rad/s "
        "(Interbotix). -->",
        '<robot name="aloha">',
        '  <link name="world"/>',
    ]
    for arm in ARMS:
        bodies = subtree(model, model.body(arm).id)
        for body in bodies:
            lines += link_element(model, body)
            lines += joint_element(model, body)
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output URDF path")
    args = parser.parse_args(argv)
    text = generate(gym_aloha_assets())
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    print(f"wrote {args.out} ({text.count('<joint ')} joints)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
