"""Action keys: the teleoperator's output must be keyed exactly like the robot's ``action_features``.

- With a uttg sim robot the keys are the robot's own (its joint names, as in ``uttg-record`` datasets).
- With any other robot they are the model's joint names plus ``--teleop.action_suffix`` (LeRobot's
  ``<joint>.pos`` convention, as so101_follower uses).
- An inner LeRobot teleoperator (leader arm) must send exactly the robot's joints (bare or with ``.pos``);
  anything else is refused at connect with both lists, rather than silently leaving joints at home.
"""

from __future__ import annotations

from collections.abc import Sequence

from uttg_collect.lerobot_plugin.errors import KeyMismatchError, PluginConfigError
from uttg_collect.lerobot_plugin.registry import SimLink


def robot_action_keys(names: Sequence[str], link: SimLink | None, suffix: str) -> tuple[str, ...]:
    if link is None:
        return tuple(f"{name}{suffix}" for name in names)
    keys = tuple(link.action_keys)
    if len(keys) != len(names):
        raise PluginConfigError(
            f"the sim robot has {len(keys)} action keys {list(keys)} but its model has "
            f"{len(names)} joints {list(names)}"
        )
    return keys


def check_inner_keys(device: str, inner: Sequence[str], names: Sequence[str], keys: Sequence[str]) -> None:
    """Refuse an inner teleoperator whose action keys are not the robot's joints (see module docstring)."""
    accepted = {alias for name in names for alias in (name, f"{name}.pos")}
    present = set(inner)
    missing = [
        key for key, name in zip(keys, names, strict=True) if name not in present and f"{name}.pos" not in present
    ]
    unexpected = [key for key in inner if key not in accepted]
    if missing or unexpected:
        raise KeyMismatchError(
            f"the inner teleoperator {device} sends {list(inner)}, but the robot's action keys are {list(keys)} "
            f"(not sent: {missing}; not robot joints: {unexpected}). Use a leader with the robot's joints, or map "
            "them with --teleop.source.joint_map='[{name: <robot joint>, key: <leader key>, sign: 1, scale: 1, "
            "offset: 0}, ...]' (or --teleop.source.mapping=fk with --teleop.source.leader_robot)"
        )
