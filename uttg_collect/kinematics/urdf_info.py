"""What the product needs from a URDF: movable joints (names, types, limits, order) and frame names.

XML is checked first so errors can name the element and the missing attribute; the joint order and the
frames then come from pinocchio (the same model PlaCo uses), built from a copy without visual/collision
geometry so that no mesh has to be found.
"""

from __future__ import annotations

import logging
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import pinocchio as pin

from uttg_collect.kinematics.errors import UrdfFrameError, UrdfLimitError, UrdfParseError

log = logging.getLogger(__name__)

MOVABLE_TYPES = ("revolute", "prismatic")
_GEOMETRY = re.compile(r"<(visual|collision)\b.*?</\1\s*>|<(visual|collision)\b[^>]*/>", re.S)


@dataclass(frozen=True)
class UrdfJoint:
    """One movable URDF joint, SI units (rad or m; rad/s or m/s)."""

    name: str
    type: str
    lower: float
    upper: float
    velocity: float
    effort: float
    parent: str
    child: str
    mimic: str | None = None
    mimic_multiplier: float = 1.0
    mimic_offset: float = 0.0


@dataclass(frozen=True)
class UrdfInfo:
    """Movable joints in pinocchio order, link/frame names and the joints supporting each frame."""

    path: Path
    robot_name: str
    root_link: str
    joints: tuple[UrdfJoint, ...]
    links: tuple[str, ...]
    frames: tuple[str, ...]
    supports: dict[str, tuple[str, ...]] = field(repr=False)
    parents: dict[str, str] = field(default_factory=dict, repr=False)  # child link -> parent link (all joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    def joint(self, name: str) -> UrdfJoint:
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)

    def require_frame(self, name: str, context: str = "") -> None:
        """Raise ``UrdfFrameError`` if ``name`` is not a link/frame of this URDF."""
        if name in self.frames:
            return
        near = [f for f in self.links if name.split("/")[-1] in f][:5]
        hint = f" Links with a similar name: {near}." if near else f" Links: {list(self.links)[:12]}..."
        where = f" (named by {context})" if context else ""
        raise UrdfFrameError(
            f'{self.path}: no <link name="{name}"> (or joint frame){where}.{hint} Use one of its link names, '
            f'or add a fixed joint with a child <link name="{name}"/> at the point you want.'
        )

    def depth(self, link: str) -> int:
        """Number of joints (fixed ones included) between the root link and ``link``."""
        n = 0
        while link in self.parents and n <= len(self.parents):
            link, n = self.parents[link], n + 1
        return n

    def supporting_joints(self, frame: str) -> tuple[str, ...]:
        """Movable joints between the root and ``frame``, root first."""
        self.require_frame(frame)
        return self.supports[frame]


def kinematic_urdf_text(text: str) -> str:
    """The URDF without ``<visual>``/``<collision>`` blocks: kinematics only, no meshes to find."""
    return _GEOMETRY.sub("", text)


def lock_joints(text: str, names: set[str]) -> str:
    """URDF text with the joints ``names`` turned into fixed joints (at position 0).

    Used to give the IK a model without finger/passive DOFs: masked DOFs still cost QP time. Only lock joints
    that move no IK frame, since the child is attached at the joint's zero position. Fixed joints named like
    a link (SO-100: link and joint "gripper") are renamed, so that frame names stay unambiguous for PlaCo.
    """
    root = ET.fromstring(text)
    links = {link.get("name") for link in root.findall("link")}
    for elem in root.findall("joint"):
        if elem.get("name") in names:
            elem.set("type", "fixed")
            for tag in ("limit", "axis", "mimic", "dynamics", "safety_controller", "calibration"):
                for child in elem.findall(tag):
                    elem.remove(child)
        if elem.get("type") == "fixed" and elem.get("name") in links:
            elem.set("name", f"{elem.get('name')}__fixed_joint")
    return ET.tostring(root, encoding="unicode")


def _float(elem: ET.Element, attr: str, default: float | None, where: str) -> float | None:
    raw = elem.get(attr)
    if raw is None:
        return default
    try:
        return float(raw)
    except ValueError:
        raise UrdfParseError(f'{where}: attribute {attr}="{raw}" is not a number') from None


def _parse_joint(elem: ET.Element, path: Path) -> UrdfJoint | None:
    name = elem.get("name", "")
    jtype = elem.get("type", "")
    where = f'{path}: <joint name="{name}" type="{jtype}">'
    if jtype in ("fixed",):
        return None
    if jtype == "continuous":
        raise UrdfLimitError(
            f"{where} is continuous (no position limits); the trajectory generator needs them. Change it to "
            f'type="revolute" and give <limit lower="-3.1416" upper="3.1416" velocity="..." effort="..."/>'
        )
    if jtype not in MOVABLE_TYPES:
        raise UrdfLimitError(f"{where}: joint type '{jtype}' is not supported; use revolute, prismatic or fixed")
    limit = elem.find("limit")
    if limit is None:
        raise UrdfLimitError(
            f'{where} has no <limit>; add <limit lower="..." upper="..." velocity="..." effort="..."/> '
            f"(rad or m, rad/s or m/s)"
        )
    lower = _float(limit, "lower", None, where)
    upper = _float(limit, "upper", None, where)
    velocity = _float(limit, "velocity", None, where)
    effort = _float(limit, "effort", 0.0, where) or 0.0
    if lower is None or upper is None:
        raise UrdfLimitError(f"{where}: <limit> lacks lower=/upper=; add both position limits")
    if not (math.isfinite(lower) and math.isfinite(upper)) or lower >= upper:
        raise UrdfLimitError(f'{where}: <limit lower="{lower}" upper="{upper}"> is not a range; need lower < upper')
    if velocity is None or not math.isfinite(velocity) or velocity <= 0:
        raise UrdfLimitError(f'{where}: <limit> needs velocity="..." > 0 (rad/s or m/s), got {velocity}')
    parent = elem.find("parent")
    child = elem.find("child")
    mimic = elem.find("mimic")
    return UrdfJoint(
        name=name,
        type=jtype,
        lower=lower,
        upper=upper,
        velocity=velocity,
        effort=effort,
        parent=parent.get("link", "") if parent is not None else "",
        child=child.get("link", "") if child is not None else "",
        mimic=mimic.get("joint") if mimic is not None else None,
        mimic_multiplier=(_float(mimic, "multiplier", 1.0, where) or 0.0) if mimic is not None else 1.0,
        mimic_offset=(_float(mimic, "offset", 0.0, where) or 0.0) if mimic is not None else 0.0,
    )


def build_pinocchio_model(path: Path) -> pin.Model:
    """Pinocchio model of ``path`` (fixed base, no geometry loaded)."""
    text = kinematic_urdf_text(Path(path).read_text(encoding="utf-8"))
    try:
        return pin.buildModelFromXML(text)
    except (RuntimeError, ValueError) as exc:
        raise UrdfParseError(f"{path}: pinocchio cannot build a model: {exc}") from exc


def read_urdf(path: str | Path) -> UrdfInfo:
    """Parse ``path``; raise ``UrdfParseError``/``UrdfLimitError`` naming the element to fix."""
    path = Path(path)
    if not path.is_file():
        raise UrdfParseError(f"{path}: URDF file not found; give the path to an existing .urdf file")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise UrdfParseError(f"{path}: not valid XML ({exc}); fix the file or regenerate it") from exc
    if root.tag != "robot":
        raise UrdfParseError(f'{path}: root element is <{root.tag}>, a URDF needs <robot name="...">')
    links = tuple(link.get("name", "") for link in root.findall("link"))
    if not links:
        raise UrdfParseError(f"{path}: <robot> has no <link> element; a URDF needs at least one link")
    by_name: dict[str, UrdfJoint] = {}
    parents: dict[str, str] = {}
    for elem in root.findall("joint"):
        child, parent = elem.find("child"), elem.find("parent")
        if child is not None and parent is not None:
            parents[child.get("link", "")] = parent.get("link", "")
        parsed = _parse_joint(elem, path)
        if parsed is not None:
            by_name[parsed.name] = parsed
    roots = [link for link in links if link not in parents]
    if len(roots) != 1:
        raise UrdfParseError(f"{path}: expected one root link (a link that is no joint's child), found {roots}")

    model = build_pinocchio_model(path)
    order = [model.names[i] for i in range(1, model.njoints)]
    missing = [n for n in order if n not in by_name]
    if missing or model.nq != len(order):
        raise UrdfParseError(
            f"{path}: pinocchio's joints {order} (nq={model.nq}) disagree with the XML {list(by_name)}"
        )
    supports: dict[str, tuple[str, ...]] = {}
    for frame in model.frames:  # a link and a joint may share a name: the link (BODY frame) wins
        chain = tuple(model.names[j] for j in model.supports[frame.parentJoint] if j > 0)
        if frame.name not in supports or frame.type == pin.FrameType.BODY:
            supports[frame.name] = chain
    return UrdfInfo(
        path=path,
        robot_name=root.get("name", path.stem),
        root_link=roots[0],
        joints=tuple(by_name[n] for n in order),
        links=links,
        frames=tuple(supports),
        supports=supports,
        parents=parents,
    )
