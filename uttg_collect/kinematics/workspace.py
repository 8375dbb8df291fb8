"""How far each end effector can reach: the physical bound an input pose is checked against.

For each end effector the chain of movable joints from the URDF root to its TCP is followed. The origin of
the root-most joint never moves (nothing above it does), so it is the arm's centre; the distance from it to
the TCP is at most the sum of the fixed offsets between consecutive joint origins, plus the TCP offset, plus
the travel of every prismatic joint (triangle inequality). That is a strict upper bound of the reach: a
pose farther away can never be reached in any joint configuration, so rejecting it never rejects a
reachable target. ``tests/kinematics/test_pose_stream.py`` checks it against FK over a joint-space sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uttg_collect.kinematics.robot_config import RobotConfig


@dataclass(frozen=True)
class ArmReach:
    """One end effector: its arm's fixed centre ``(3,)`` in the robot base frame and its reach [m]."""

    name: str
    center: np.ndarray
    reach: float


def arm_reaches(robot: RobotConfig) -> tuple[ArmReach, ...]:
    """Centre and strict reach upper bound of each of ``robot.end_effectors`` (in order), from the URDF."""
    import pinocchio as pin

    from uttg_collect.kinematics.fk import ForwardKinematics

    fk = ForwardKinematics(robot)
    model, data = fk.model, fk.data
    pin.forwardKinematics(model, data, pin.neutral(model))
    out = []
    for k, ee in enumerate(robot.end_effectors):
        frame = model.frames[fk._frame_ids[k]]
        chain = []
        joint = frame.parentJoint
        while joint > 0:
            chain.append(joint)
            joint = model.parents[joint]
        chain.reverse()
        tcp_in_joint = frame.placement.homogeneous @ ee.tcp_offset
        reach = float(np.linalg.norm(tcp_in_joint[:3, 3]))
        for i, joint in enumerate(chain):
            if i > 0:
                reach += float(np.linalg.norm(model.jointPlacements[joint].translation))
            if model.joints[joint].shortname().startswith("JointModelP"):  # PX/PY/PZ/PrismaticUnaligned
                q = model.joints[joint].idx_q
                reach += float(max(abs(model.lowerPositionLimit[q]), abs(model.upperPositionLimit[q])))
        if chain:
            center_world = data.oMi[chain[0]].translation
        else:  # a TCP on a fixed frame: it cannot move at all
            center_world = (data.oMf[fk._frame_ids[k]].homogeneous @ ee.tcp_offset)[:3, 3]
        center = (fk.base_T_world @ np.append(center_world, 1.0))[:3]
        out.append(ArmReach(ee.name, center, reach))
    return tuple(out)


def reaches_for(
    robot: str | None, action_names: tuple[str, ...], num_end_effectors: int
) -> tuple[ArmReach, ...] | None:
    """The reaches of ``robot`` (a name or parameter file), or, when None, of the known robots whose action
    layout is ``action_names`` (the largest reach per end effector when several match); None when none does.

    Sources only see the pipeline's action layout, so this is how a receiver finds its robot's bound.
    """
    from uttg_collect.kinematics.robot_config import available_robots, load_robot

    if robot is not None:
        config = load_robot(robot)
        if len(config.end_effectors) != num_end_effectors:
            raise ValueError(
                f"robot {robot!r} has {len(config.end_effectors)} end effectors, the pipeline {num_end_effectors}"
            )
        return arm_reaches(config)
    matches = []
    for name in available_robots():
        try:
            config = load_robot(name)
        except ValueError:  # a broken user file is reported when that robot is used, not here
            continue
        if config.action_names == tuple(action_names) and len(config.end_effectors) == num_end_effectors:
            matches.append(arm_reaches(config))
    if not matches:
        return None
    best = matches[0]
    for other in matches[1:]:
        best = tuple(a if a.reach >= b.reach else b for a, b in zip(best, other))
    return best
