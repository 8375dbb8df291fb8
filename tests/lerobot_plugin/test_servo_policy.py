"""A trained policy through ``uttg_servo`` with the stock CLIs: ``lerobot-rollout`` records an episode, and
``lerobot-replay`` plays it back through the servo.

The policy is ACT trained for a few CPU steps on two scripted episodes (its actions are poor; what is tested is
the path, and that whatever a policy sends reaches the robot through the servo's guard without an error).
LeRobot 0.6.1 gives a policy only ``.pos`` joint features, so the sim robot uses ``--robot.joint_suffix=.pos``
throughout, as a LeRobot arm's keys read.
"""

from __future__ import annotations

import ast
import json
import re

import pytest

from tests.lerobot_plugin.test_record_train import _cli, act_train_args, cli_env, dataset_args  # noqa: F401

pytestmark = [pytest.mark.slow, pytest.mark.timeout(1200)]

CAMERA = "{top: {type: uttg_mujoco, width: 128, height: 96}}"


def _servo_summary(log: str) -> dict:
    """The servo process's closing summary (a Python dict literal in its log line)."""
    match = re.search(r"uttg_servo closed after \d+ writes: (\{.*\})", log)
    assert match, log[-3000:]
    return ast.literal_eval(match.group(1))


def test_a_policy_rolls_out_and_replays_through_uttg_servo(tmp_path, cli_env):  # noqa: F811
    demo = tmp_path / "demo"
    _cli(
        "lerobot-record",
        [
            "--robot.type=uttg_sim_aloha",
            "--robot.joint_suffix=.pos",
            f"--robot.cameras={CAMERA}",
            "--teleop.type=uttg",
            "--teleop.source.type=scripted",
            *dataset_args("local/demo", demo, 2, 2),
        ],
        cli_env,
        tmp_path,
    )
    info = json.loads((demo / "meta" / "info.json").read_text())
    assert info["features"]["action"]["names"][0] == "left_waist.pos"
    train = tmp_path / "train"
    _cli("lerobot-train", act_train_args("local/demo", demo, train), cli_env, tmp_path, timeout=600)
    policy = train / "checkpoints" / "000003" / "pretrained_model"
    servo = [
        "--robot.type=uttg_servo",
        "--robot.inner.type=uttg_sim_aloha",
        "--robot.inner.joint_suffix=.pos",
        f"--robot.inner.cameras={CAMERA}",
        "--robot.generator.mode=fast",
    ]
    rollout = tmp_path / "rollout"
    log = _cli(
        "lerobot-rollout",
        [
            "--strategy.type=episodic",
            *servo,
            f"--policy.path={policy}",
            *dataset_args("local/rollout_demo", rollout, 1, 4),
        ],
        cli_env,
        tmp_path,
        timeout=400,
    )
    summary = _servo_summary(log)
    assert summary["error"] is None and summary["inputs"].get("accepted", 0) > 30, summary
    assert summary["writes"] > 4 * 200 * 0.8  # the servo wrote at 200 Hz all along the episode
    assert "failed a write" not in log and "Rollout finished" in log

    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    recorded = LeRobotDataset("local/rollout_demo", root=rollout, video_backend="pyav")
    # LeRobot's loop runs ACT on the CPU next to the sim's camera: 6-24 Hz here, so frames, not 30 fps
    assert recorded.meta.robot_type == "uttg_servo" and len(recorded) >= 10
    assert recorded[len(recorded) - 1]["action"].shape == (14,)

    log = _cli(
        "lerobot-replay",
        [
            *servo,
            "--dataset.repo_id=local/rollout_demo",
            f"--dataset.root={rollout}",
            "--dataset.episode=0",
            "--play_sounds=false",
        ],
        cli_env,
        tmp_path,
        timeout=400,
    )
    summary = _servo_summary(log)
    assert summary["error"] is None and summary["inputs"].get("accepted", 0) >= len(recorded) * 0.9, summary
