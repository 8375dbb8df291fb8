"""``--ik.*`` / ``--teleop.ik.*``: how pose inputs become joint targets (PlaCo IK, ``kinematics/ik.py``).

Here, not in ``kinematics/``, because config classes import it and that package loads pinocchio."""

from __future__ import annotations

import math
from dataclasses import dataclass

from uttg_collect.errors import ConfigError

#: posture-task weight toward home: keeps a 6-DoF wrist from flipping its roll joints by ~pi when the path
#: crosses the wrist singularity (costs < 1 mm of pose error near home)
DEFAULT_POSTURE_WEIGHT = 1e-4


class IKSettingsError(ConfigError):
    """An ``ik.*`` setting that cannot work."""


@dataclass
class IKSettings:
    #: PlaCo posture weight toward home for pose inputs (null = PlaCo IK's own default)
    posture_weight: float | None = DEFAULT_POSTURE_WEIGHT

    def __post_init__(self) -> None:
        w = self.posture_weight
        if w is not None and (
            isinstance(w, bool) or not isinstance(w, (int, float)) or not (math.isfinite(w) and w >= 0)
        ):
            raise IKSettingsError(f"ik.posture_weight must be a number >= 0 (or null), got {w!r}")
