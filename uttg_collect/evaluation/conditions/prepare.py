"""Turn loaded episodes and a condition into the benchmark's inputs and truths (shared by the CLI and the bench)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uttg_collect.errors import ConfigError
from uttg_collect.evaluation.conditions.presets import Condition
from uttg_collect.evaluation.conditions.streams import joint_condition_inputs, pose_condition_inputs


@dataclass
class Prepared:
    """What ``stream.benchmark`` takes: episodes (the truth's recording), inputs and truths (None = default)."""

    episodes: list
    inputs: dict | None
    truths: dict | None
    summary: dict


def prepare(robot, loaded: list, pose_file: bool, cond: Condition, rate_in: float) -> Prepared:
    """``loaded``: joint ``Episode`` or ``PoseEpisode`` objects (``pose_file``), already selected."""
    from uttg_collect.evaluation.pose_inputs import solve_episodes

    if pose_file and cond.space == "joint" and not cond.is_clean:
        raise ConfigError(
            f"--condition {cond.name} degrades joints, but the input holds poses; give a joint "
            "recording or a pose condition (phone-wifi, vr-wifi, vision-hand)"
        )
    if cond.space == "pose":
        poses = loaded if pose_file else fk_pose_episodes(robot, loaded)
        episodes, inputs, truths, summary = pose_condition_inputs(robot, poses, cond, rate_in)
        return Prepared(episodes, inputs, truths, summary)
    if pose_file:
        episodes, inputs, summary = solve_episodes(robot, loaded, rate_in)
        return Prepared(episodes, inputs, None, summary)
    if cond.is_clean:
        return Prepared(loaded, None, None, {})
    inputs, truths = joint_condition_inputs(loaded, cond, rate_in, np.asarray(robot.arm_indices))
    sent = sum(len(truths[ep.index][0]) for ep in loaded)
    delivered = sum(len(inputs[ep.index].stamps) for ep in loaded)
    return Prepared(loaded, inputs, truths, {"inputs_delivered": delivered / max(sent, 1)})


def fk_pose_episodes(robot, episodes: list) -> list:
    """The FK pose stream of joint episodes (in-limit joints, as ``scripts/make_pose_stream.py`` writes it)."""
    from uttg_collect.evaluation.pose_inputs import PoseEpisode
    from uttg_collect.kinematics.fk import ForwardKinematics

    fk, clip = ForwardKinematics(robot), robot.action_limits().clip_position
    grip = list(robot.gripper_indices)
    return [
        PoseEpisode(
            ep.index,
            ep.times,
            fk.from_action(np.array([clip(a)[0] for a in ep.values])),
            ep.values[:, grip] if grip else None,
        )
        for ep in episodes
    ]
