"""Joint input of one robot as TCP-pose input for another: the source robot's FK, then the target's IK.

The poses are the source robot's TCP frames in its base frame, taken as the target's base frame (absolute,
no re-anchoring), the grippers its normalized gripper joints (0..1): the same mapping as a leader arm with
``--source.mapping fk --source.anchor absolute``. The target's PlaCo IK runs in the rig, as for any pose input.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from uttg_collect.replay.recorded_input import InputRows


def joints_to_poses(rows: InputRows, source_robot: str) -> InputRows:
    from uttg_collect.kinematics import load_robot
    from uttg_collect.kinematics.fk import ForwardKinematics

    assert rows.q is not None  # joint rows
    robot = load_robot(source_robot)
    fk = ForwardKinematics(robot)
    poses = np.stack([np.asarray(fk.from_action(q), dtype=float) for q in rows.q]) if len(rows) else None
    grippers = list(robot.gripper_indices)
    gripper = np.clip(rows.q[:, grippers], 0.0, 1.0) if grippers else None
    return replace(rows, kind="poses", q=None, poses=poses, gripper=gripper)
