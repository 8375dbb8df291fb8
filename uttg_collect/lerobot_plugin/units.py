"""Action units of the robot LeRobot drives, versus the SI units the generator plans in.

The trajectory generator, the limits and the IK work in SI units (rad, m) with grippers normalized to 0..1.
uttg sim robots take exactly that (``--teleop.units=si``). LeRobot's arm drivers with ``use_degrees=true``
(so100/so101/koch followers and leaders) speak degrees for the joints and 0..100 for the gripper:
``--teleop.units=degrees`` converts the inner leader's readings on the way in and the command on the way out.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from uttg_collect.lerobot_plugin.errors import PluginConfigError
from uttg_collect.sources.joint_map import JointMapEntry

UNITS = ("si", "degrees")


def unit_scales(num_actions: int, gripper_indices: Sequence[int], units: str) -> np.ndarray:
    """Robot units per SI unit, per action ``(A,)``: what the command is multiplied by before it is sent."""
    if units not in UNITS:
        raise PluginConfigError(f"--teleop.units must be one of {', '.join(UNITS)}, got {units!r}")
    scales = np.ones(num_actions)
    if units == "degrees":
        scales[:] = 180.0 / math.pi
        scales[list(gripper_indices)] = 100.0
    return scales


def leader_entries(names: Sequence[str], inner_keys: Sequence[str], scales: np.ndarray) -> list[JointMapEntry]:
    """Joint-map entries reading each robot joint from the inner teleoperator's key, converted to SI."""
    present = set(inner_keys)
    entries = []
    for name, scale in zip(names, scales, strict=True):
        key = name if name in present else f"{name}.pos"
        entries.append(JointMapEntry(name=name, key=key, scale=1.0 / float(scale)))
    return entries
