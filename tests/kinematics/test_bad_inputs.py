"""Bad URDFs and parameter files fail loudly, naming the file, the element or key, and the fix."""

from __future__ import annotations

from pathlib import Path

import pytest

from uttg_collect.kinematics import (
    RobotConfigError,
    UrdfFrameError,
    UrdfLimitError,
    UrdfParseError,
    load_robot,
)
from uttg_collect.kinematics.urdf_info import read_urdf

TWO_LINK = """<?xml version="1.0"?>
<robot name="toy">
  <link name="base"/>
  <link name="arm"/>
  <link name="tool"/>
  <joint name="j1" type="{j1_type}">
    <parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    {j1_limit}
  </joint>
  <joint name="j2" type="revolute">
    <parent link="arm"/><child link="tool"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" velocity="2" effort="1"/>
  </joint>
</robot>
"""
GOOD_LIMIT = '<limit lower="-2" upper="2" velocity="1.5" effort="1"/>'


def write(tmp_path: Path, text: str, name: str = "toy.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_good_toy_urdf_parses(tmp_path: Path) -> None:
    info = read_urdf(write(tmp_path, TWO_LINK.format(j1_type="revolute", j1_limit=GOOD_LIMIT)))
    assert info.joint_names == ("j1", "j2")
    assert (info.joints[0].lower, info.joints[0].upper, info.joints[0].velocity) == (-2.0, 2.0, 1.5)
    assert info.root_link == "base"
    assert info.supporting_joints("tool") == ("j1", "j2")


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(UrdfParseError, match="not found"):
        read_urdf(tmp_path / "nope.urdf")


def test_not_xml(tmp_path: Path) -> None:
    path = write(tmp_path, "<robot name='x'><link name='a'>")
    with pytest.raises(UrdfParseError, match=r"toy\.urdf.*not valid XML"):
        read_urdf(path)


def test_not_a_robot(tmp_path: Path) -> None:
    with pytest.raises(UrdfParseError, match="<robot"):
        read_urdf(write(tmp_path, "<mujoco/>"))


def test_joint_without_limit_names_joint_and_fix(tmp_path: Path) -> None:
    path = write(tmp_path, TWO_LINK.format(j1_type="revolute", j1_limit=""))
    with pytest.raises(UrdfLimitError) as err:
        read_urdf(path)
    msg = str(err.value)
    assert "toy.urdf" in msg and 'name="j1"' in msg and "add <limit" in msg


def test_joint_without_velocity(tmp_path: Path) -> None:
    path = write(tmp_path, TWO_LINK.format(j1_type="revolute", j1_limit='<limit lower="-1" upper="1" effort="1"/>'))
    with pytest.raises(UrdfLimitError, match="velocity"):
        read_urdf(path)


def test_continuous_joint_is_refused_with_advice(tmp_path: Path) -> None:
    path = write(tmp_path, TWO_LINK.format(j1_type="continuous", j1_limit=""))
    with pytest.raises(UrdfLimitError, match='continuous.*type="revolute"'):
        read_urdf(path)


def test_missing_frame(tmp_path: Path) -> None:
    info = read_urdf(write(tmp_path, TWO_LINK.format(j1_type="revolute", j1_limit=GOOD_LIMIT)))
    with pytest.raises(UrdfFrameError, match=r'toy\.urdf.*<link name="gripper">'):
        info.require_frame("gripper")


def test_param_file_with_reordered_joints_is_refused(edited_config) -> None:
    def swap(d):
        d["joints"][0], d["joints"][1] = d["joints"][1], d["joints"][0]

    with pytest.raises(RobotConfigError, match=r"key 'joints'.*different order"):
        load_robot(edited_config("franka", swap))


def test_param_file_with_renamed_joint_is_refused(edited_config) -> None:
    def rename(d):
        d["joints"][2]["name"] = "panda_joint_3"

    with pytest.raises(RobotConfigError, match=r"missing \['panda_joint3'\].*\['panda_joint_3'\]"):
        load_robot(edited_config("franka", rename))


def test_param_file_wider_than_urdf(edited_config) -> None:
    def widen(d):
        d["joints"][1]["upper"] = 2.5

    with pytest.raises(RobotConfigError, match=r"joints\[1\]\.lower/upper.*never widen"):
        load_robot(edited_config("franka", widen))


def test_param_file_unknown_key(edited_config) -> None:
    with pytest.raises(RobotConfigError, match="'max_vel_factr': unknown key"):
        load_robot(edited_config("franka", lambda d: d.update(max_vel_factr=0.5)))


def test_param_file_bad_number_names_key(edited_config) -> None:
    def bad(d):
        d["joints"][3]["jerk"]["value"] = "fast"

    with pytest.raises(RobotConfigError, match=r"joints\[3\]\.jerk\.value.*expected a number"):
        load_robot(edited_config("franka", bad))


def test_param_file_missing_home_entry(edited_config) -> None:
    with pytest.raises(RobotConfigError, match=r"home\.gripper.*missing"):
        load_robot(edited_config("franka", lambda d: d["home"].pop("gripper")))


def test_param_file_home_out_of_range(edited_config) -> None:
    with pytest.raises(RobotConfigError, match=r"home\.joint4.*outside"):
        load_robot(edited_config("franka", lambda d: d["home"].update(joint4=0.5)))


def test_param_file_unknown_frame(edited_config) -> None:
    def bad(d):
        d["end_effectors"][0]["frame"] = "panda_gripper"

    with pytest.raises(UrdfFrameError, match=r"end_effectors\[0\]\.frame"):
        load_robot(edited_config("franka", bad))


def test_param_file_negative_factor(edited_config) -> None:
    with pytest.raises(RobotConfigError, match="'max_acc_factor': must be > 0"):
        load_robot(edited_config("aloha", lambda d: d.update(max_acc_factor=0)))


def test_param_file_with_broken_urdf_reference(edited_config) -> None:
    with pytest.raises(RobotConfigError, match="key 'urdf'.*not found"):
        load_robot(edited_config("aloha", lambda d: d.update(urdf="/nonexistent/robot.urdf")))


def test_unknown_robot_name_lists_known_ones() -> None:
    with pytest.raises(RobotConfigError, match=r"unknown robot 'r2d2'.*aloha.*uttg-config generate"):
        load_robot("r2d2")
