"""The inner robot's action keys, in the order of the robot parameter file's actions.

The servo plans in the parameter file's action order and SI units; the inner robot takes a dict keyed by its
own ``action_features``. Each model action maps to the inner key of the same name, bare or with LeRobot's
``.pos`` suffix; anything else is refused with both lists, rather than leaving a joint uncommanded.
"""

from __future__ import annotations

from collections.abc import Sequence

from uttg_collect.lerobot_plugin.errors import KeyMismatchError


def inner_action_keys(inner_type: str, inner_keys: Sequence[str], names: Sequence[str]) -> tuple[str, ...]:
    """The inner robot's key of each model action ``names[i]`` (see module docstring)."""
    present = set(inner_keys)
    keys: list[str] = []
    missing: list[str] = []
    for name in names:
        key = name if name in present else f"{name}.pos"
        if key in present:
            keys.append(key)
        else:
            missing.append(name)
    unexpected = sorted(present - set(keys))
    if missing or unexpected:
        raise KeyMismatchError(
            f"the inner robot {inner_type} takes actions {list(inner_keys)}, but the robot model's actions are "
            f"{list(names)} (not taken by the robot: {missing}; not in the model: {unexpected}). Give the "
            "parameter file of this robot as --robot.robot_model (uttg-config generate --urdf ...)"
        )
    return tuple(keys)
