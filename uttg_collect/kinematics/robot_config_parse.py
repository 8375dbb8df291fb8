"""Read a robot parameter file (YAML) and check it against its URDF; errors name the offending key."""

from __future__ import annotations

import logging
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uttg_collect.kinematics.errors import RobotConfigError, UrdfError
from uttg_collect.kinematics.package_paths import resolve_uri
from uttg_collect.kinematics.pose import pose_from_xyz_rpy
from uttg_collect.kinematics.robot_config_types import ActionEntry, EndEffector, GripperSpec, JointSpec, LimitValue
from uttg_collect.kinematics.robot_defaults import parse_defaults
from uttg_collect.kinematics.urdf_info import UrdfInfo, read_urdf

log = logging.getLogger(__name__)

PACKAGED_CONFIGS = Path(__file__).resolve().parent.parent / "robots" / "configs"
TOP_LEVEL_KEYS = {
    "name",
    "description",
    "urdf",
    "base_frame",
    "max_vel_factor",
    "max_acc_factor",
    "max_jerk_factor",
    "joints",
    "grippers",
    "action",
    "end_effectors",
    "home",
    "passive",
    "defaults",
}
REQUIRED_KEYS = ("name", "urdf", "joints", "action", "end_effectors", "home")
TOL = 1e-9
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when available: ~10x faster, same result


def robot_search_paths() -> list[Path]:
    """Where robot names are looked up, first match wins: ``$UTTG_ROBOT_PATH``, ``./configs/robots``, packaged."""
    paths = [Path(p) for p in os.environ.get("UTTG_ROBOT_PATH", "").split(os.pathsep) if p]
    paths.append(Path.cwd() / "configs" / "robots")
    paths.append(PACKAGED_CONFIGS)
    return paths


class _Reader:
    """Typed access to a YAML mapping that reports ``file: key 'a.b[2].c': problem; what to do``."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, key: str, problem: str) -> RobotConfigError:
        return RobotConfigError(f"{self.path}: key '{key}': {problem}")

    def mapping(self, value: Any, key: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(key, f"expected a mapping (key: value lines), got {type(value).__name__}")
        return value

    def sequence(self, value: Any, key: str) -> list[Any]:
        if not isinstance(value, list):
            raise self.fail(key, f"expected a list ('- ' items), got {type(value).__name__}")
        return value

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"expected a non-empty string, got {value!r}")
        return value

    def number(self, value: Any, key: str, positive: bool = False, allow_inf: bool = False) -> float:
        if isinstance(value, str) and value.strip().lower() in ("inf", ".inf", "+inf"):
            value = math.inf
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"expected a number, got {value!r}")
        x = float(value)
        if math.isnan(x) or (math.isinf(x) and not allow_inf):
            raise self.fail(key, f"expected a finite number, got {value!r}")
        if positive and x <= 0:
            raise self.fail(key, f"must be > 0, got {x}")
        return x

    def vector(self, value: Any, key: str, length: int) -> np.ndarray:
        items = self.sequence(value, key)
        if len(items) != length:
            raise self.fail(key, f"expected {length} numbers, got {len(items)}")
        return np.array([self.number(v, f"{key}[{i}]") for i, v in enumerate(items)])

    def limit(self, value: Any, key: str) -> LimitValue:
        """``{value: 10.0, source: project-chosen}`` or a bare number (source 'unlabelled')."""
        if isinstance(value, dict):
            unknown = set(value) - {"value", "source"}
            if unknown:
                raise self.fail(f"{key}.{sorted(unknown)[0]}", "unknown key; a limit has 'value' and 'source'")
            if "value" not in value:
                raise self.fail(f"{key}.value", "missing; give the limit as {value: NUMBER, source: TEXT}")
            source = str(value.get("source", "unlabelled"))
            return LimitValue(self.number(value["value"], f"{key}.value", positive=True, allow_inf=True), source)
        return LimitValue(self.number(value, key, positive=True, allow_inf=True), "unlabelled")


def _parse_joints(r: _Reader, raw: Any, urdf: UrdfInfo) -> tuple[JointSpec, ...]:
    items = r.sequence(raw, "joints")
    names = [r.string(r.mapping(it, f"joints[{i}]").get("name"), f"joints[{i}].name") for i, it in enumerate(items)]
    expected = list(urdf.joint_names)
    if names != expected:
        missing = [n for n in expected if n not in names]
        extra = [n for n in names if n not in expected]
        detail = (
            f"missing {missing}, not in the URDF {extra}"
            if missing or extra
            else f"same joints in a different order; the URDF order is {expected}"
        )
        raise r.fail(
            "joints",
            f"does not match the movable joints of {urdf.path}: {detail}. Regenerate the file "
            f"with `uttg-config generate` or fix the list",
        )
    specs = []
    for i, item in enumerate(items):
        key = f"joints[{i}]"
        uj = urdf.joints[i]
        unknown = set(item) - {"name", "type", "lower", "upper", "velocity", "acceleration", "jerk"}
        if unknown:
            raise r.fail(f"{key}.{sorted(unknown)[0]}", "unknown key")
        jtype = item.get("type", uj.type)
        if jtype != uj.type:
            raise r.fail(f"{key}.type", f"'{jtype}' but the URDF joint '{uj.name}' is {uj.type}")
        for k in ("lower", "upper", "velocity", "acceleration", "jerk"):
            if k not in item:
                raise r.fail(f"{key}.{k}", f"missing for joint '{uj.name}'")
        lower = r.number(item["lower"], f"{key}.lower")
        upper = r.number(item["upper"], f"{key}.upper")
        velocity = r.number(item["velocity"], f"{key}.velocity", positive=True)
        if lower < uj.lower - TOL or upper > uj.upper + TOL or lower >= upper:
            raise r.fail(
                f"{key}.lower/upper",
                f"[{lower}, {upper}] must be a range inside the URDF's "
                f"[{uj.lower}, {uj.upper}] for '{uj.name}' (tighten, never widen)",
            )
        if velocity > uj.velocity * (1 + TOL):
            raise r.fail(
                f"{key}.velocity",
                f"{velocity} exceeds the URDF's {uj.velocity} for '{uj.name}'; lower it or use max_vel_factor",
            )
        specs.append(
            JointSpec(
                uj.name,
                uj.type,
                lower,
                upper,
                velocity,
                r.limit(item["acceleration"], f"{key}.acceleration"),
                r.limit(item["jerk"], f"{key}.jerk"),
            )
        )
    return tuple(specs)


def _parse_grippers(r: _Reader, raw: Any, joint_names: tuple[str, ...]) -> tuple[GripperSpec, ...]:
    grippers = []
    for i, item in enumerate(r.sequence(raw or [], "grippers")):
        key = f"grippers[{i}]"
        item = r.mapping(item, key)
        unknown = set(item) - {"name", "joints", "closed", "open", "velocity", "acceleration", "jerk"}
        if unknown:
            raise r.fail(f"{key}.{sorted(unknown)[0]}", "unknown key")
        name = r.string(item.get("name"), f"{key}.name")
        joints = tuple(
            r.string(j, f"{key}.joints[{k}]") for k, j in enumerate(r.sequence(item.get("joints"), f"{key}.joints"))
        )
        if not joints:
            raise r.fail(f"{key}.joints", "needs at least one URDF joint")
        for k, j in enumerate(joints):
            if j not in joint_names:
                raise r.fail(f"{key}.joints[{k}]", f"'{j}' is not a movable URDF joint; joints: {list(joint_names)}")
        closed = r.vector(item.get("closed"), f"{key}.closed", len(joints))
        opened = r.vector(item.get("open"), f"{key}.open", len(joints))
        if abs(opened[0] - closed[0]) < 1e-12:
            raise r.fail(f"{key}.open", "first joint's open and closed positions are equal; they define the scale")
        for limit in ("velocity", "acceleration", "jerk"):
            if limit not in item:
                raise r.fail(f"{key}.{limit}", "missing (normalized units per second, e.g. {value: 4.0, source: ...})")
        grippers.append(
            GripperSpec(
                name,
                joints,
                closed,
                opened,
                r.limit(item["velocity"], f"{key}.velocity"),
                r.limit(item["acceleration"], f"{key}.acceleration"),
                r.limit(item["jerk"], f"{key}.jerk"),
            )
        )
    return tuple(grippers)


def _parse_action(
    r: _Reader, raw: Any, joint_names: tuple[str, ...], grippers: tuple[GripperSpec, ...]
) -> tuple[ActionEntry, ...]:
    entries: list[ActionEntry] = []
    used_joints: dict[str, str] = {}
    gripper_names = [g.name for g in grippers]
    for i, item in enumerate(r.sequence(raw, "action")):
        key = f"action[{i}]"
        item = r.mapping(item, key)
        name = r.string(item.get("name"), f"{key}.name")
        if ("joint" in item) == ("gripper" in item):
            raise r.fail(key, "give exactly one of 'joint: URDF_JOINT' or 'gripper: GRIPPER_NAME'")
        if "joint" in item:
            joint = r.string(item["joint"], f"{key}.joint")
            if joint not in joint_names:
                raise r.fail(f"{key}.joint", f"'{joint}' is not a movable URDF joint; joints: {list(joint_names)}")
            if joint in used_joints:
                raise r.fail(f"{key}.joint", f"'{joint}' is already driven by '{used_joints[joint]}'")
            used_joints[joint] = name
            entries.append(ActionEntry(name, joint=joint))
        else:
            gripper = r.string(item["gripper"], f"{key}.gripper")
            if gripper not in gripper_names:
                raise r.fail(f"{key}.gripper", f"'{gripper}' is not defined under 'grippers' ({gripper_names})")
            if any(e.gripper == gripper for e in entries):
                raise r.fail(f"{key}.gripper", f"gripper '{gripper}' appears twice in the action")
            for j in grippers[gripper_names.index(gripper)].joints:
                if j in used_joints:
                    raise r.fail(f"{key}.gripper", f"its joint '{j}' is already driven by '{used_joints[j]}'")
                used_joints[j] = name
            entries.append(ActionEntry(name, gripper=gripper))
    names = [e.name for e in entries]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise r.fail("action", f"duplicate action names {duplicates}")
    unused = [g for g in gripper_names if not any(e.gripper == g for e in entries)]
    if unused:
        raise r.fail("grippers", f"gripper(s) {unused} are defined but not in 'action'; add an action entry")
    if not entries:
        raise r.fail("action", "is empty; list at least one joint")
    return tuple(entries)


def _parse_end_effectors(
    r: _Reader, raw: Any, urdf: UrdfInfo, action: tuple[ActionEntry, ...]
) -> tuple[EndEffector, ...]:
    ees = []
    for i, item in enumerate(r.sequence(raw, "end_effectors")):
        key = f"end_effectors[{i}]"
        item = r.mapping(item, key)
        name = r.string(item.get("name"), f"{key}.name")
        frame = r.string(item.get("frame"), f"{key}.frame")
        urdf.require_frame(frame, context=f"{r.path} key '{key}.frame'")
        tcp = r.mapping(item.get("tcp", {}) or {}, f"{key}.tcp")
        offset = pose_from_xyz_rpy(
            r.vector(tcp.get("xyz", [0, 0, 0]), f"{key}.tcp.xyz", 3),
            r.vector(tcp.get("rpy", [0, 0, 0]), f"{key}.tcp.rpy", 3),
        )
        chain = set(urdf.supporting_joints(frame))
        indices = tuple(k for k, e in enumerate(action) if e.joint is not None and e.joint in chain)
        if not indices:
            raise r.fail(f"{key}.frame", f"'{frame}' is not moved by any arm joint of the action")
        ees.append(EndEffector(name, frame, offset, indices))
    names = [e.name for e in ees]
    if len(set(names)) != len(names):
        raise r.fail("end_effectors", f"duplicate names {names}")
    return tuple(ees)


def _parse_home(r: _Reader, raw: Any, action: tuple[ActionEntry, ...], joints: tuple[JointSpec, ...]) -> np.ndarray:
    home = r.mapping(raw, "home")
    names = [e.name for e in action]
    extra = [k for k in home if k not in names]
    if extra:
        raise r.fail(f"home.{extra[0]}", f"not an action name; action names: {names}")
    values = []
    for e in action:
        if e.name not in home:
            raise r.fail(f"home.{e.name}", "missing; home needs a value for every action entry")
        v = r.number(home[e.name], f"home.{e.name}")
        lo, hi = (0.0, 1.0) if e.gripper is not None else next((j.lower, j.upper) for j in joints if j.name == e.joint)
        if not lo - TOL <= v <= hi + TOL:
            raise r.fail(f"home.{e.name}", f"{v} is outside the limits [{lo}, {hi}]")
        values.append(v)
    arr = np.array(values)
    arr.setflags(write=False)
    return arr


def _parse_passive(
    r: _Reader,
    raw: Any,
    joints: tuple[JointSpec, ...],
    action: tuple[ActionEntry, ...],
    grippers: tuple[GripperSpec, ...],
) -> dict[str, float]:
    driven = {e.joint for e in action if e.joint} | {j for g in grippers for j in g.joints}
    given = r.mapping(raw or {}, "passive")
    passive: dict[str, float] = {}
    for j in joints:
        if j.name in driven:
            if j.name in given:
                raise r.fail(f"passive.{j.name}", "this joint is driven by the action; remove it from 'passive'")
            continue
        v = r.number(given[j.name], f"passive.{j.name}") if j.name in given else float(np.clip(0.0, j.lower, j.upper))
        if not j.lower - TOL <= v <= j.upper + TOL:
            raise r.fail(f"passive.{j.name}", f"{v} outside [{j.lower}, {j.upper}]")
        passive[j.name] = v
    unknown = [k for k in given if k not in passive]
    if unknown:
        raise r.fail(f"passive.{unknown[0]}", "not a movable URDF joint")
    if passive:
        log.info("%s: joints %s are not in the action; IK holds them at %s", r.path, list(passive), passive)
    return passive


def parse_robot_file(path: Path) -> dict[str, Any]:
    """Keyword arguments for ``RobotConfig`` from the YAML file at ``path`` (validated against its URDF)."""
    r = _Reader(path)
    try:
        data = yaml.load(path.read_text(encoding="utf-8"), Loader=_LOADER)
    except yaml.YAMLError as exc:
        raise RobotConfigError(f"{path}: not valid YAML: {exc}") from exc
    data = r.mapping(data, "<top level>")
    unknown = sorted(set(data) - TOP_LEVEL_KEYS)
    if unknown:
        raise r.fail(unknown[0], f"unknown key; allowed keys are {sorted(TOP_LEVEL_KEYS)}")
    for key in REQUIRED_KEYS:
        if key not in data:
            raise r.fail(key, "missing; see configs/robots/README.md for the file format")
    urdf_ref = r.string(data["urdf"], "urdf")
    try:
        urdf_file = resolve_uri(urdf_ref, path.parent)
        urdf = read_urdf(urdf_file)
    except UrdfError as exc:
        raise RobotConfigError(f"{path}: key 'urdf': {exc}") from exc
    joints = _parse_joints(r, data["joints"], urdf)
    joint_names = tuple(j.name for j in joints)
    grippers = _parse_grippers(r, data.get("grippers"), joint_names)
    action = _parse_action(r, data["action"], joint_names, grippers)
    base_frame = r.string(data.get("base_frame", urdf.root_link), "base_frame")
    urdf.require_frame(base_frame, context=f"{path} key 'base_frame'")
    factors = {
        k: r.number(data.get(k, 1.0), k, positive=True) for k in ("max_vel_factor", "max_acc_factor", "max_jerk_factor")
    }
    return dict(
        name=r.string(data["name"], "name"),
        source_path=path,
        urdf=urdf_ref,
        base_frame=base_frame,
        joints=joints,
        action=action,
        grippers=grippers,
        end_effectors=_parse_end_effectors(r, data["end_effectors"], urdf, action),
        home_action=_parse_home(r, data["home"], action, joints),
        passive=_parse_passive(r, data.get("passive"), joints, action, grippers),
        description=str(data.get("description", "")),
        defaults=parse_defaults(data.get("defaults"), path),
        urdf_info=urdf,
        **factors,
    )
