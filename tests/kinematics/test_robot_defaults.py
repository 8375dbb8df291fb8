"""The ``defaults:`` block of robot parameter files: read by every entry point, unknown keys refused."""

from __future__ import annotations

import pytest

from uttg_collect.kinematics.errors import RobotConfigError
from uttg_collect.kinematics.robot_defaults import RobotDefaults, load_robot_defaults, parse_defaults


def test_packaged_robots_carry_their_defaults():
    aloha, franka = load_robot_defaults("aloha"), load_robot_defaults("franka")
    assert (aloha.env, aloha.fps, aloha.cameras, aloha.width, aloha.height) == (
        "aloha_transfer_cube",
        50,
        ("top",),
        640,
        480,
    )
    assert (franka.env, franka.fps, franka.cameras) == ("franka_pick_cube", 30, ("front", "wrist"))
    assert aloha.task and franka.task and aloha.episode_time_s > 0


def test_unknown_key_is_refused_naming_it_and_the_allowed_ones():
    with pytest.raises(RobotConfigError, match="defaults.fsp") as err:
        parse_defaults({"fsp": 30}, "robot.yaml")
    assert "episode_time_s" in str(err.value)


@pytest.mark.parametrize(
    "raw", [{"fps": 0}, {"width": 1.5}, {"cameras": "top"}, {"episode_time_s": -1}, {"task": 3}, []]
)
def test_bad_values_are_refused(raw):
    with pytest.raises(RobotConfigError, match="defaults"):
        parse_defaults(raw, "robot.yaml")


def test_a_file_without_the_block_takes_the_neutral_defaults():
    assert parse_defaults(None, "x.yaml") == RobotDefaults()
    assert "env" not in RobotDefaults().to_yaml()


def test_a_robot_file_with_a_bad_block_does_not_load(tmp_path):
    from uttg_collect.kinematics import load_robot
    from uttg_collect.kinematics.robot_config import find_robot_file

    text = find_robot_file("franka").read_text()
    bad = tmp_path / "franka.yaml"
    bad.write_text(text.replace("  fps: 30", "  fps: 30\n  colour: red").replace("package://", "package://"))
    with pytest.raises(RobotConfigError, match="defaults.colour"):
        load_robot(bad)
