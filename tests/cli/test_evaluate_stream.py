"""``uttg-evaluate stream`` end to end on small synthetic recordings (joint and pose inputs)."""

import json

import numpy as np
import pytest

from uttg_collect.cli.evaluate import main
from uttg_collect.kinematics.fk import ForwardKinematics
from uttg_collect.kinematics.robot_config import load_robot

KEYS = {"mav", "jerk_rms", "latency_ms", "tracking_error", "max_error", "limit_violations", "nonfinite",
        "plan_ms_mean", "plan_ms_p99", "episodes", "tracking_error_lag0"}


def joint_recording(robot, seconds=2.5, rate=50.0, episodes=2):
    t = np.arange(0, seconds, 1 / rate)
    rows, ids, stamps = [], [], []
    for ep in range(episodes):
        phase = np.linspace(0, 2, robot.action_dim) + ep
        q = robot.home_action + 0.15 * np.sin(2 * np.pi * 0.5 * t[:, None] + phase)
        q[:, list(robot.gripper_indices)] = 0.5
        rows.append(q)
        ids.append(np.full(len(t), ep))
        stamps.append(t)
    return np.concatenate(stamps), np.concatenate(rows), np.concatenate(ids)


def run_json(capsys, *args):
    assert main(["stream", *args, "--json", "-"]) == 0
    return json.loads(capsys.readouterr().out)


def test_joint_stream_json_contract(tmp_path, capsys):
    robot = load_robot("aloha")
    t, q, ep = joint_recording(robot)
    path = tmp_path / "joints.npz"
    np.savez(path, timestamp=t, action=q.astype(np.float32), episode_index=ep)
    out = run_json(capsys, "--input", str(path), "--robot", "aloha", "--rate-in", "25", "--rate-out", "200",
                   "--methods", "zoh,linear,uttg-smooth,uttg-rapid+kf:mu=0.3:horizon_ms=30", "--episodes", "0,1",
                   "--dump", str(tmp_path / "dump.npz"), "--plot", str(tmp_path / "plot.png"))
    assert out["rate_in"] == 25 and out["rate_out"] == 200
    assert set(out["results"]) == {"zoh", "linear", "uttg-smooth", "uttg-rapid+kf:mu=0.3:horizon_ms=30"}
    for result in out["results"].values():
        assert KEYS <= set(result)
    assert out["results"]["uttg-smooth"]["limit_violations"] == 0
    assert out["results"]["zoh"]["mav"] > out["results"]["uttg-smooth"]["mav"]
    dump = np.load(tmp_path / "dump.npz")
    assert dump["out_q__linear__1"].shape[1] == 14 and "ref_t__0" in dump.files
    assert (tmp_path / "plot.png").stat().st_size > 10_000


def test_pose_stream_goes_through_ik(tmp_path, capsys):
    robot = load_robot("franka")
    t, q, ep = joint_recording(robot, episodes=1)
    poses = ForwardKinematics(robot).from_action(q)
    path = tmp_path / "poses.npz"
    np.savez(path, pose=poses[:, 0], gripper=q[:, 7])  # no timestamp: --input-rate gives it
    out = run_json(capsys, "--input", str(path), "--robot", "franka", "--input-rate", "50", "--rate-in", "25",
                   "--methods", "linear,uttg-fast")
    for result in out["results"].values():
        assert result["ik_pos_err_mm_p95"] < 1.0 and result["ik_rot_err_deg_p95"] < 0.5
        assert result["ik_ms_p99"] > 0


@pytest.mark.parametrize(
    ("content", "message"),
    [({"foo": np.zeros(3)}, "no 'action' array"), ({"action": np.zeros((20, 14))}, "--input-rate")],
)
def test_bad_recordings_are_explained(tmp_path, capsys, content, message):
    path = tmp_path / "bad.npz"
    np.savez(path, **content)
    assert main(["stream", "--input", str(path), "--methods", "linear"]) == 2
    assert message in capsys.readouterr().err


def test_wrong_width_and_unknown_method(tmp_path, capsys):
    path = tmp_path / "narrow.npz"
    t = np.arange(0, 1, 0.02)
    np.savez(path, timestamp=t, action=np.zeros((len(t), 5)))
    assert main(["stream", "--input", str(path), "--robot", "aloha", "--methods", "linear"]) == 2
    assert "takes 14" in capsys.readouterr().err
    assert main(["stream", "--input", str(path), "--methods", "splines"]) == 2
    assert "choose from" in capsys.readouterr().err
