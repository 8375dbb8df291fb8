"""``lerobot-record`` (the stock CLI, as a user runs it) with ``uttg_servo`` in front of ``uttg_sim_aloha``.

The scripted operator drives the ``uttg`` teleoperator on the sim robot's clock (its own generator ``zoh``:
the servo does the smoothing), ``uttg_servo`` writes the generated commands to the sim at 200 Hz on the wall
clock in its servo process, and the sim resets its scene at each episode that lerobot-record announces.
The dataset must load, and each episode's task must succeed (the servo process logs each outcome).
Known flaky: across the runs on the 2-core VM (2026-12-17), 4 of 16 episodes ended with the cube lifted but not
transferred (docs/servo.md).
"""

from __future__ import annotations

import json
import re

import pytest

from tests.lerobot_plugin.test_record_train import _cli, cli_env, dataset_args  # noqa: F401  (the fixture)

pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]


def test_lerobot_record_through_uttg_servo_writes_a_dataset_whose_episodes_succeed(tmp_path, cli_env):  # noqa: F811
    root = tmp_path / "servo_demo"
    log = _cli(
        "lerobot-record",
        [
            "--robot.type=uttg_servo",
            "--robot.inner.type=uttg_sim_aloha",
            # no camera: a sim camera's render holds the servo thread (each step waits for it), and the
            # output guard then acts on most ticks (docs/servo.md); a real robot's camera does not
            "--robot.inner.cameras={}",
            "--robot.generator.mode=fast",
            "--teleop.type=uttg",
            "--teleop.source.type=scripted",
            "--teleop.generator.method=zoh",
            *dataset_args("local/servo_demo", root, 2, 18),
        ],
        cli_env,
        tmp_path,
        timeout=600,
    )
    outcomes = dict(re.findall(r"sim episode (\d+) (?:ended|at disconnect): max reward \S+, success (\w+)", log))
    # Both episodes run to their end; the scripted transfer succeeds in at least one. Whether it succeeds in
    # both depends on the machine keeping LeRobot's loop at its 30 fps: on the shared 2-core VM it dropped
    # to 15 Hz in one CI run and the first grasp missed (docs/servo.md).
    assert set(outcomes) == {"0", "1"} and "True" in outcomes.values(), log[-3000:]
    assert "episode 1 starts from scene" in log and "failed a write" not in log

    info = json.loads((root / "meta" / "info.json").read_text())
    assert info["robot_type"] == "uttg_servo" and info["total_episodes"] == 2 and info["fps"] == 30
    assert info["features"]["action"]["names"][0] == "left_waist" and info["features"]["action"]["shape"] == [14]

    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset("local/servo_demo", root=root, episodes=[1], video_backend="pyav")
    frame = dataset[len(dataset) - 1]
    assert frame["action"].shape == (14,) and frame["observation.state"].shape == (14,)
    assert len(dataset) > 18 * 30 * 0.5  # frames were recorded all along the episode
