"""`uttg-config generate` works on any URDF with limits (ALOHA, Panda, UR5, SO-100) and `show` reads it back."""

from __future__ import annotations

import sysconfig
from pathlib import Path

import numpy as np
import pytest
import yaml

from uttg_collect.cli.config import main
from uttg_collect.kinematics import load_robot
from uttg_collect.kinematics.ik import PoseIK
from uttg_collect.kinematics.urdf_info import read_urdf

ERD = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
ALOHA_URDF = Path(__file__).resolve().parents[2] / "uttg_collect" / "robots" / "aloha" / "aloha.urdf"

CASES = {
    "panda": (ERD / "panda_description/urdf/panda.urdf", ["hand=panda_hand"], ["panda_finger_joint1"]),
    "aloha2": (
        ALOHA_URDF,
        ["left=vx300s_left/gripper_link", "right=vx300s_right/gripper_link"],
        ["left=vx300s_left/left_finger", "right=vx300s_right/left_finger"],
    ),
    "ur5": (ERD / "ur_description/urdf/ur5_robot.urdf", ["tool0"], []),
    "so100": (ERD / "so_arm_description/urdf/so100.urdf", [], ["gripper"]),  # default EE: deepest arm link
}


@pytest.mark.parametrize("name", list(CASES))
def test_generate_then_load_and_show(name: str, tmp_path: Path, capsys) -> None:
    urdf, ees, grippers = CASES[name]
    out = tmp_path / "configs" / "robots" / f"{name}.yaml"
    argv = ["generate", "--urdf", str(urdf), "--out", str(out)]
    for ee in ees:
        argv += ["--ee", ee]
    for g in grippers:
        argv += ["--gripper", g]
    assert main(argv) == 0
    text = out.read_text()
    assert "source:" in text and "default: 5 x velocity" in text  # acc/jerk labelled by source

    robot = load_robot(out)
    info = read_urdf(urdf)
    assert robot.joint_names == info.joint_names
    lim = robot.joint_limits(apply_factors=False)
    assert lim.lower == pytest.approx([j.lower for j in info.joints])
    assert lim.velocity == pytest.approx([j.velocity for j in info.joints])
    assert robot.action_dim == len(info.joints) - sum(len(g.joints) for g in robot.grippers) - len(robot.passive) + len(
        robot.grippers
    )
    home_q = robot.home_joints
    assert np.all(home_q >= lim.lower) and np.all(home_q <= lim.upper)

    # the generated file drives IK with no code change
    ik = PoseIK(robot)
    target = ik.forward(robot.home_action)
    target[:, :3, 3] += 0.01
    first = ik.solve(target).pos_err_mm
    for _ in range(10):
        res = ik.solve(target)
    assert np.isfinite(res.q).all()
    if len(robot.end_effectors[0].action_indices) >= 6:
        assert res.pos_err_mm < 1.0  # UR5's generated home (zeros) is singular: slower, still sub-mm
    else:  # a 5-DoF arm (SO-100) cannot hold orientation while translating: closest pose, smaller error
        assert res.pos_err_mm < first

    capsys.readouterr()
    assert main(["show", "--robot", str(out)]) == 0
    shown = capsys.readouterr().out
    assert robot.action_names[0] in shown and "acc source" in shown
    if name == "so100":
        assert robot.end_effectors[0].frame == "gripper"  # not the jaw, which the gripper joint moves


def test_generated_panda_file_is_human_editable_yaml(tmp_path: Path) -> None:
    out = tmp_path / "p.yaml"
    main(["generate", "--urdf", str(CASES["panda"][0]), "--gripper", "panda_finger_joint1", "--out", str(out)])
    data = yaml.safe_load(out.read_text())
    assert data["urdf"].startswith("package://example-robot-data/")  # no machine path in the file
    gripper = data["grippers"][0]
    assert gripper["joints"] == ["panda_finger_joint1", "panda_finger_joint2"]  # mimic joint follows
    assert data["action"][-1] == {"name": "gripper", "gripper": "gripper"}
    assert data["home"]["panda_joint4"] == pytest.approx(-1.5708, abs=1e-3)  # 0 is outside: mid-range


def test_generate_refuses_unknown_frame_and_existing_file(tmp_path: Path, capsys) -> None:
    out = tmp_path / "x.yaml"
    assert main(["generate", "--urdf", str(CASES["ur5"][0]), "--ee", "nope", "--out", str(out)]) == 2
    assert "nope" in capsys.readouterr().err and not out.exists()
    assert main(["generate", "--urdf", str(CASES["ur5"][0]), "--out", str(out)]) == 0
    assert main(["generate", "--urdf", str(CASES["ur5"][0]), "--out", str(out)]) == 2  # no --force


def test_show_packaged_robot_by_name(capsys) -> None:
    assert main(["show", "--robot", "franka"]) == 0
    out = capsys.readouterr().out
    assert "franka-fci: ddq_max" in out and "joint7" in out and "gripper(0-1)" in out


def test_show_bad_robot_returns_error(capsys) -> None:
    assert main(["show", "--robot", "does-not-exist"]) == 2
    assert "unknown robot" in capsys.readouterr().err
