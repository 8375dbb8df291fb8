"""Turn a joint-space recording into an end-effector pose stream (FK of each sample) for IK benchmarks.

    uv run python scripts/make_pose_stream.py --input ../shared/data/aloha_transfer_cube_human_dev.npz \
        --robot aloha --out outputs/aloha_dev_poses.npz

Writes ``timestamp`` (N,), ``pose`` (N, E, 4, 4) in the robot base frame, ``gripper`` (N, G) and
``episode_index`` (N,): the format ``uttg-evaluate stream`` accepts for pose inputs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from uttg_collect.kinematics.fk import ForwardKinematics
from uttg_collect.kinematics.robot_config import load_robot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--input", required=True, type=Path)
    parser.add_argument("--robot", default="aloha")
    parser.add_argument("--out", required=True, type=Path)
    args = parser.parse_args()
    robot = load_robot(args.robot)
    data = np.load(args.input)
    action = np.asarray(data["action"], dtype=float)
    clipped = robot.action_limits().clip_position  # FK of in-limit joints, as the follower would command
    poses = ForwardKinematics(robot).from_action(np.array([clipped(a)[0] for a in action]))
    out = {
        "timestamp": np.asarray(data["timestamp"], dtype=float),
        "pose": poses,
        "gripper": action[:, list(robot.gripper_indices)],
    }
    if "episode_index" in data.files:
        out["episode_index"] = data["episode_index"]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.out, **out)
    print(f"wrote {args.out}: {len(action)} samples, pose {poses.shape}")


if __name__ == "__main__":
    main()
