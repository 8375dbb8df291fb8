"""Write a robot parameter file from a URDF: URDF limits, labelled acceleration/jerk defaults, EE frames, grippers.

URDFs carry no acceleration or jerk limits. The defaults below are deliberately simple and *labelled* in the
file so nobody mistakes them for vendor data: acceleration = 5 x velocity limit (full speed in 0.2 s),
jerk = 20 x acceleration (full acceleration in 0.05 s). Replace them with the vendor's values when known.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from uttg_collect.kinematics.errors import RobotConfigError, UrdfFrameError
from uttg_collect.kinematics.package_paths import package_reference
from uttg_collect.kinematics.robot_defaults import RobotDefaults
from uttg_collect.kinematics.urdf_info import UrdfInfo, UrdfJoint, read_urdf

ACC_PER_VEL = 5.0
JERK_PER_ACC = 20.0
DEFAULT_ACC_SOURCE = "default: 5 x velocity (full speed in 0.2 s)"
DEFAULT_JERK_SOURCE = "default: 20 x acceleration (full acceleration in 0.05 s)"
GRIPPER_VEL_SOURCE = "urdf: finger velocity / stroke"

SECTION_COMMENTS = {
    "urdf": "URDF file: relative to this file, absolute, or package://NAME/... (ROS_PACKAGE_PATH, cmeel wheels,\n"
    "Python packages are searched).",
    "base_frame": "Frame in which pose targets (4x4) are expressed.",
    "max_vel_factor": "Scale factors applied to every velocity / acceleration / jerk limit\n"
    "(UTTG's maxVelFactor / maxAccFactor / maxJerkFactor).",
    "joints": "Every movable URDF joint, in URDF order (checked on load). lower/upper/velocity come from the URDF\n"
    "(SI: rad, m, rad/s, m/s; you may tighten them, never widen). URDFs have no acceleration/jerk limits:\n"
    "each value says where it comes from ('default: ...' = uttg-config's placeholder, replace it with the\n"
    "vendor's value when known).",
    "grippers": "Each gripper is one normalized action value g (0 closed .. 1 open):\n"
    "joint k = closed[k] + g * (open[k] - closed[k]).\n"
    "Its limits are in normalized units (1/s, 1/s^2, 1/s^3).",
    "action": "The action vector, in order: an arm joint (URDF name) or a gripper.",
    "end_effectors": "IK targets: a URDF frame plus a TCP offset (xyz in m, rpy in rad) in that frame.",
    "home": "Home configuration, per action name (grippers normalized).",
    "passive": "Movable joints that are not in the action: held at these positions.",
    "defaults": "What uttg-record, the LeRobot plugin, uttg-replay and uttg-evaluate use unless told otherwise\n"
    "(add env: NAME once the robot has a simulation).",
}


@dataclass(frozen=True)
class GripperRequest:
    """``--gripper [NAME=]JOINT``: the URDF joint that drives a gripper (its mimic joints follow)."""

    name: str
    joint: str


@dataclass(frozen=True)
class EndEffectorRequest:
    """``--ee [NAME=]FRAME``."""

    name: str
    frame: str


def parse_named(text: str) -> tuple[str | None, str]:
    """``"left=vx300s_left/gripper_link"`` → ``("left", "vx300s_left/gripper_link")``; no ``=`` → ``(None, text)``."""
    if "=" in text:
        name, value = text.split("=", 1)
        return name.strip(), value.strip()
    return None, text.strip()


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]+", "_", text).strip("_") or "ee"


def _leaf_frame(info: UrdfInfo, not_arm: set[str]) -> str:
    """The deepest link moved by the most arm joints and by no gripper/passive joint (e.g. a tool frame)."""
    candidates = [link for link in info.links if not set(info.supports.get(link, ())) & not_arm] or list(info.links)
    return max(
        candidates, key=lambda link: (len(info.supports.get(link, ())), info.depth(link), -info.links.index(link))
    )


def _home_value(joint: UrdfJoint) -> float:
    """0 when it is comfortably inside the range (10 % margin), else mid-range."""
    margin = 0.1 * (joint.upper - joint.lower)
    if joint.lower + margin <= 0.0 <= joint.upper - margin:
        return 0.0
    return round(0.5 * (joint.lower + joint.upper), 6)


def _limit(value: float, source: str) -> dict[str, Any]:
    return {"value": float(round(value, 6)), "source": source}


def default_parameters(
    urdf_path: Path,
    name: str,
    end_effectors: list[EndEffectorRequest],
    grippers: list[GripperRequest],
    urdf_reference: str | None = None,
) -> dict[str, Any]:
    """Parameter-file content for ``urdf_path`` (a plain dict, in file order)."""
    info = read_urdf(urdf_path)
    names = info.joint_names
    gripper_joints: dict[str, list[tuple[str, float, float]]] = {}  # gripper -> [(joint, mult, offset)]
    for g in grippers:
        if g.joint not in names:
            raise UrdfFrameError(
                f"{urdf_path}: --gripper {g.joint}: no movable joint of that name; joints: {list(names)}"
            )
        members = [(g.joint, 1.0, 0.0)]
        members += [(j.name, j.mimic_multiplier, j.mimic_offset) for j in info.joints if j.mimic == g.joint]
        gripper_joints[g.name] = members
    in_gripper = {j for members in gripper_joints.values() for j, _, _ in members}
    passive = {j.name: _home_value(j) for j in info.joints if j.mimic and j.name not in in_gripper}

    joints = []
    for j in info.joints:
        acc = ACC_PER_VEL * j.velocity
        joints.append(
            {
                "name": j.name,
                "type": j.type,
                "lower": j.lower,
                "upper": j.upper,
                "velocity": j.velocity,
                "acceleration": _limit(acc, DEFAULT_ACC_SOURCE),
                "jerk": _limit(JERK_PER_ACC * acc, DEFAULT_JERK_SOURCE),
            }
        )

    gripper_entries = []
    for gname, members in gripper_joints.items():
        master = info.joint(members[0][0])
        closed = [mult * master.lower + off for _, mult, off in members]
        opened = [mult * master.upper + off for _, mult, off in members]
        vel = master.velocity / (master.upper - master.lower)
        gripper_entries.append(
            {
                "name": gname,
                "joints": [m[0] for m in members],
                "closed": closed,
                "open": opened,
                "velocity": _limit(vel, GRIPPER_VEL_SOURCE),
                "acceleration": _limit(ACC_PER_VEL * vel, DEFAULT_ACC_SOURCE),
                "jerk": _limit(JERK_PER_ACC * ACC_PER_VEL * vel, DEFAULT_JERK_SOURCE),
            }
        )

    action: list[dict[str, str]] = []
    home: dict[str, float] = {}
    placed: set[str] = set()
    for j in info.joints:  # URDF order; a gripper sits where its driving joint is
        if j.name in passive or j.name in placed:
            continue
        owner = next((g for g, members in gripper_joints.items() if j.name in [m[0] for m in members]), None)
        if owner is None:
            action.append({"name": j.name, "joint": j.name})
            home[j.name] = _home_value(j)
        else:
            action.append({"name": owner, "gripper": owner})
            home[owner] = 1.0
            placed.update(m[0] for m in gripper_joints[owner])

    ee_requests = end_effectors or [EndEffectorRequest("ee", _leaf_frame(info, in_gripper | set(passive)))]
    ees = []
    for req in ee_requests:
        info.require_frame(req.frame, context="--ee")
        ees.append({"name": req.name, "frame": req.frame, "tcp": {"xyz": [0.0, 0.0, 0.0], "rpy": [0.0, 0.0, 0.0]}})
    if not action:
        raise RobotConfigError(f"{urdf_path}: no movable joint left for the action (all are grippers or mimic joints)")

    params: dict[str, Any] = {
        "name": name,
        "description": f"Generated by `uttg-config generate` from {Path(urdf_path).name}",
        "urdf": urdf_reference or str(urdf_path),
        "base_frame": info.root_link,
        "max_vel_factor": 1.0,
        "max_acc_factor": 1.0,
        "max_jerk_factor": 1.0,
        "joints": joints,
        "grippers": gripper_entries,
        "action": action,
        "end_effectors": ees,
        "home": home,
    }
    if passive:
        params["passive"] = passive
    params["defaults"] = RobotDefaults().to_yaml()
    return params


def end_effector_requests(values: list[str]) -> list[EndEffectorRequest]:
    out = []
    for v in values:
        name, frame = parse_named(v)
        out.append(EndEffectorRequest(name or (_slug(frame.split("/")[-1]) if len(values) > 1 else "ee"), frame))
    return out


def gripper_requests(values: list[str]) -> list[GripperRequest]:
    out = []
    for v in values:
        name, joint = parse_named(v)
        out.append(GripperRequest(name or ("gripper" if len(values) == 1 else f"gripper_{_slug(joint)}"), joint))
    return out


class _CompactDumper(yaml.SafeDumper):
    """Block style for sections, flow style for short leaf mappings (``{value: .., source: ..}``) and lists."""


def _is_scalar(x: Any) -> bool:
    return not isinstance(x, (dict, list, tuple))


def _represent_dict(dumper: yaml.SafeDumper, data: dict[str, Any]) -> yaml.Node:
    leaf = len(data) <= 3 and all(
        _is_scalar(v) or (isinstance(v, list) and all(map(_is_scalar, v))) for v in data.values()
    )
    return dumper.represent_mapping("tag:yaml.org,2002:map", data.items(), flow_style=leaf)


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.Node:
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=all(map(_is_scalar, data)))


class _Section(dict[str, Any]):
    """A top-level ``{key: value}``: always block style."""


_CompactDumper.add_representer(
    _Section, lambda d, data: d.represent_mapping("tag:yaml.org,2002:map", data.items(), flow_style=False)
)
_CompactDumper.add_representer(dict, _represent_dict)
_CompactDumper.add_representer(list, _represent_list)


def dump_parameters(params: dict[str, Any], header: str = "") -> str:
    """YAML text with a comment above each section; leaf mappings/lists in flow style for compactness."""
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    for key, value in params.items():
        if key in SECTION_COMMENTS:
            lines.append("")
            lines += [f"# {c}" for c in SECTION_COMMENTS[key].splitlines()]
        text = yaml.dump(_Section({key: value}), Dumper=_CompactDumper, sort_keys=False, width=120, allow_unicode=True)
        lines.append(text.rstrip("\n"))
    return "\n".join(lines) + "\n"


def relative_reference(urdf_path: Path, out_path: Path) -> str:
    """How the parameter file at ``out_path`` names ``urdf_path``: ``package://`` for installed packages,
    relative when both live in one tree, else absolute (no machine paths for installed robots)."""
    urdf_abs, out_dir = Path(urdf_path).resolve(), Path(out_path).resolve().parent
    packaged = package_reference(urdf_abs)
    if packaged is not None:
        return packaged
    try:
        rel = os.path.relpath(urdf_abs, out_dir)
    except ValueError:  # different drives on Windows
        return str(urdf_abs)
    return str(urdf_abs) if rel.count("..") > 3 else rel
