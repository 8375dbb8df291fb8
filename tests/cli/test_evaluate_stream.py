"""``uttg-evaluate stream`` end to end on small synthetic recordings (joint and pose inputs)."""

import json

import numpy as np
import pytest

from uttg_collect.cli.evaluate import main
from uttg_collect.kinematics.fk import ForwardKinematics
from uttg_collect.kinematics.robot_config import load_robot

KEYS = {
    "mav",
    "jerk_rms",
    "latency_ms",
    "tracking_error",
    "max_error",
    "limit_violations",
    "nonfinite",
    "plan_ms_mean",
    "plan_ms_p99",
    "episodes",
    "tracking_error_lag0",
    "tracking_error_feasible",
    "tracking_error_lag0_feasible",
}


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
    out = run_json(
        capsys,
        "--input",
        str(path),
        "--robot",
        "aloha",
        "--rate-in",
        "25",
        "--rate-out",
        "200",
        "--methods",
        "zoh,linear,uttg-smooth,uttg-rapid+kf:mu=0.3:horizon_ms=30",
        "--episodes",
        "0,1",
        "--dump",
        str(tmp_path / "dump.npz"),
        "--plot",
        str(tmp_path / "plot.png"),
    )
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
    out = run_json(
        capsys,
        "--input",
        str(path),
        "--robot",
        "franka",
        "--input-rate",
        "50",
        "--rate-in",
        "25",
        "--methods",
        "linear,uttg-fast",
    )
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


def joint_file(tmp_path, robot, **kw):
    t, q, ep = joint_recording(robot, **kw)
    path = tmp_path / "joints.npz"
    np.savez(path, timestamp=t, action=q, episode_index=ep)
    return path


def test_transport_delay_is_scored_against_the_true_motion(tmp_path, capsys):
    path = joint_file(tmp_path, load_robot("aloha"), episodes=1)
    out = run_json(capsys, "--input", str(path), "--methods", "linear", "--delay-ms", "80")
    assert out["condition"]["name"] == "clean" and out["delay_ms"] == 80
    assert out["results"]["linear"]["latency_ms"] == pytest.approx(40 + 80, abs=1.0)


def test_joint_condition_with_flags_writes_what_it_ran(tmp_path, capsys):
    path = joint_file(tmp_path, load_robot("aloha"), episodes=1)
    flags = ["--input", str(path), "--methods", "linear", "--condition", "leader-usb", "--stamps", "arrival"]
    flags += ["--loss", "0.1:2", "--jitter", "lognormal:median=5:p99=40", "--noise-mrad", "1", "--seed", "4"]
    out = run_json(capsys, *flags)
    cond = out["condition"]
    assert (cond["stamps"], cond["loss"], cond["loss_burst"], cond["noise_mrad"], cond["seed"]) == (
        "arrival",
        0.1,
        2.0,
        1.0,
        4,
    )
    assert cond["jitter"] == "lognormal:median=5:p99=40"
    linear = out["results"]["linear"]
    assert 0.5 < linear["inputs_delivered"] < 1.0
    assert linear["latency_ms"] > 45  # the random delay shows as lag behind the true motion
    again = run_json(capsys, *flags)
    assert again["results"]["linear"]["mav"] == linear["mav"]  # deterministic under a seed


def test_pose_condition_runs_the_fk_pose_stream_through_ik(tmp_path, capsys):
    path = joint_file(tmp_path, load_robot("franka"), episodes=1, seconds=2.0)
    out = run_json(
        capsys,
        "--input",
        str(path),
        "--robot",
        "franka",
        "--methods",
        "linear",
        "--condition",
        "phone-wifi",
        "--noise-mm",
        "0.5",
    )
    assert out["rate_in"] == 30 and out["condition"]["space"] == "pose"
    assert out["condition"]["noise_mm"] == 0.5 and out["condition"]["noise_deg"] == 0.3
    linear = out["results"]["linear"]
    assert linear["ik_invalid_poses"] == 0 and 0.8 < linear["inputs_delivered"] <= 1.0
    assert linear["latency_ms"] > 1000 / 30  # one input period plus the Wi-Fi delay behind the truth


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--condition", "wifi"], "choose from clean, leader-usb"),
        (["--condition", "leader-usb", "--noise-mm", "1"], "--noise-mm applies to poses"),
        (["--condition", "phone-wifi", "--noise-mrad", "1"], "choose a joint condition"),
        (["--condition", "phone-wifi", "--jitter-ms", "2"], "--jitter uniform:ms=W"),
        (["--loss", "often"], "RATE:BURST"),
        (["--jitter", "gauss"], "lognormal:median=M:p99=P"),
    ],
)
def test_bad_conditions_exit_2_with_one_line(tmp_path, capsys, flags, message):
    path = joint_file(tmp_path, load_robot("aloha"), episodes=1, seconds=1.0)
    assert main(["stream", "--input", str(path), "--methods", "linear", *flags]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_joint_condition_on_a_pose_file_is_refused(tmp_path, capsys):
    robot = load_robot("franka")
    t, q, _ = joint_recording(robot, episodes=1, seconds=1.0)
    path = tmp_path / "poses.npz"
    np.savez(path, timestamp=t, pose=ForwardKinematics(robot).from_action(q)[:, 0], gripper=q[:, 7])
    assert main(["stream", "--input", str(path), "--robot", "franka", "--condition", "leader-usb"]) == 2
    assert "give a joint recording or a pose condition" in capsys.readouterr().err
