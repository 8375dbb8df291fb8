"""The ``defaults:`` block of a robot parameter file: what every entry point uses unless told otherwise.

``uttg-record``, the LeRobot sim robots, ``uttg-replay`` and ``uttg-evaluate`` read the robot's sim env,
dataset fps, cameras, image size, episode length and task string from here, so a robot's defaults are
written once, next to its limits. :func:`load_robot_defaults` reads only this block (no URDF), so it is
cheap enough for config parsing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import yaml

from uttg_collect.kinematics.errors import RobotConfigError


@dataclass(frozen=True)
class RobotDefaults:
    #: simulated env of this robot (None: no simulation; pass --env)
    env: str | None = None
    #: dataset frames per second
    fps: int = 30
    #: cameras recorded as observation.images.<camera>
    cameras: tuple[str, ...] = ()
    #: camera image size [px]
    width: int = 640
    height: int = 480
    #: episode length cap [s]
    episode_time_s: float = 20.0
    #: task string stored with every frame
    task: str = ""

    def to_yaml(self) -> dict[str, Any]:
        """The block as ``uttg-config generate`` writes it (no ``env`` when there is no simulation)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["cameras"] = list(self.cameras)
        if self.env is None:
            del out["env"]
        return out


KEYS = tuple(f.name for f in fields(RobotDefaults))


def parse_defaults(raw: Any, path: Path | str) -> RobotDefaults:
    """The ``defaults:`` mapping of ``path``, checked; unknown keys are refused with the allowed ones."""
    if raw is None:
        return RobotDefaults()
    if not isinstance(raw, dict):
        raise RobotConfigError(f"{path}: key 'defaults': expected a mapping, got {type(raw).__name__}")
    unknown = sorted(set(raw) - set(KEYS))
    if unknown:
        raise RobotConfigError(f"{path}: key 'defaults.{unknown[0]}': unknown key; allowed keys are {list(KEYS)}")

    def fail(key: str, problem: str) -> RobotConfigError:
        return RobotConfigError(f"{path}: key 'defaults.{key}': {problem}")

    values: dict[str, Any] = {}
    for key in ("fps", "width", "height"):
        if key in raw:
            v = raw[key]
            if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
                raise fail(key, f"expected an integer > 0, got {v!r}")
            values[key] = v
    if "episode_time_s" in raw:
        v = raw["episode_time_s"]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise fail("episode_time_s", f"expected a number > 0 [s], got {v!r}")
        values["episode_time_s"] = float(v)
    if "cameras" in raw:
        v = raw["cameras"]
        if not isinstance(v, list) or not all(isinstance(c, str) and c for c in v):
            raise fail("cameras", f"expected a list of camera names, got {v!r}")
        values["cameras"] = tuple(v)
    for key in ("env", "task"):
        if key in raw and raw[key] is not None:
            if not isinstance(raw[key], str):
                raise fail(key, f"expected a string, got {raw[key]!r}")
            values[key] = raw[key]
    return RobotDefaults(**values)


def load_robot_defaults(name_or_path: str | Path) -> RobotDefaults:
    """The defaults of a robot by name (``aloha``) or parameter file path, without loading its URDF."""
    from uttg_collect.kinematics.robot_config import find_robot_file
    from uttg_collect.kinematics.robot_config_parse import _LOADER

    path = find_robot_file(name_or_path)
    try:
        data = yaml.load(path.read_text(encoding="utf-8"), Loader=_LOADER)
    except (OSError, yaml.YAMLError) as exc:
        raise RobotConfigError(f"{path}: cannot read: {exc}") from exc
    return parse_defaults(data.get("defaults") if isinstance(data, dict) else None, path)
