"""Which action entries are arm joints (rad) and which are normalized grippers, for a recorded robot.

Smoothness, latency and limit figures use the arm joints only, as the recorder's own metrics do: grippers
move in normalized units and are commanded to their limits on purpose.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

logger = logging.getLogger(__name__)

GRIPPER_WORDS = ("gripper", "finger")


@dataclass(frozen=True)
class ActionLayout:
    names: tuple[str, ...]
    arm: tuple[int, ...]
    grippers: tuple[int, ...]
    #: actuators the recorder plans independently (``RobotConfig.actuator_groups``); None = all together
    groups: tuple[tuple[int, ...], ...] | None = None

    def unit(self, index: int) -> str:
        return "normalized" if index in self.grippers else "rad"


def action_layout(robot: str | None, names: Sequence[str]) -> ActionLayout:
    """The robot's layout from its parameter file when it matches ``names``, else guessed from the names."""
    names = tuple(names)
    if robot:
        try:
            from uttg_collect.kinematics import load_robot

            config = load_robot(robot)
            if not names or tuple(config.action_names) == names:
                return ActionLayout(
                    tuple(config.action_names),
                    tuple(config.arm_indices),
                    tuple(config.gripper_indices),
                    tuple(config.actuator_groups),
                )
            logger.warning(
                "robot %r has actions %s, the dataset %s; guessing arm joints from the names",
                robot,
                list(config.action_names),
                list(names),
            )
        except Exception as err:  # noqa: BLE001 - unknown robot or unreadable URDF: fall back to names
            logger.warning("robot %r cannot be loaded (%s); guessing arm joints from the action names", robot, err)
    grippers = tuple(i for i, n in enumerate(names) if any(w in n.lower() for w in GRIPPER_WORDS))
    arm = tuple(i for i in range(len(names)) if i not in grippers)
    return ActionLayout(names, arm, grippers)
