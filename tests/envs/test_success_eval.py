"""``uttg-evaluate success`` on a recording made here (a scripted transfer), never on the shared data."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scripted import aloha_transfer
from simple_followers import simple_factory

from tests.lerobot_plugin.motion_bounds import assert_within_limits
from uttg_collect.cli.evaluate import main as evaluate_main
from uttg_collect.envs.aloha import AlohaEnv
from uttg_collect.evaluation.success import (
    RecordingFormatError,
    SuccessBenchmark,
    format_table,
    load_recordings,
    report_dict,
    resample,
)

CUBE = np.array([0.0, 0.5, 0.05, 1.0, 0.0, 0.0, 0.0])


class _Taker:
    """Records the 50 Hz commands a scripted policy sends."""

    def __init__(self, env):
        self.env, self.actions = env, []

    def __getattr__(self, name):
        return getattr(self.env, name)

    def step_until(self, t_end, command):
        self.actions.append(np.asarray(command, dtype=float))
        return self.env.step_until(t_end, command)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """Two episodes in the shared file's layout: a successful transfer and a miss (cube elsewhere)."""
    with AlohaEnv() as env:
        env.reset(cube_pose=CUBE)
        taker = _Taker(env)
        aloha_transfer(taker, believed_cube=CUBE, rate=50.0)
    actions = np.array(taker.actions, dtype=np.float32)
    n = len(actions)
    miss = CUBE.copy()
    miss[:2] = [0.15, 0.42]
    path = tmp_path_factory.mktemp("rec") / "scripted.npz"
    np.savez(
        path,
        action=np.concatenate([actions, actions]),
        episode_index=np.repeat(np.array([3, 8], dtype=np.int32), n),
        frame_index=np.tile(np.arange(n, dtype=np.int32), 2),
        timestamp=np.tile((np.arange(n) / 50.0).astype(np.float32), 2),
        episodes=np.array([3, 8], dtype=np.int32),
        initial_cube_pose=np.stack([CUBE, miss]),
        fps=np.array(50),
    )
    return path


def test_load_recordings_groups_episodes(recording):
    recs = load_recordings(recording)
    assert [r.episode for r in recs] == [3, 8]
    assert recs[0].actions.shape[1] == 14 and recs[0].fps == 50.0
    assert recs[1].poses["cube_pose"][0] == pytest.approx(0.15)
    assert recs[0].t[2] == 0.04  # float32 stamps rounded onto the sample grid
    assert [r.episode for r in load_recordings(recording, [8])] == [8]
    with pytest.raises(RecordingFormatError, match="episodes \\[5\\]"):
        load_recordings(recording, [5])


def test_load_recordings_names_missing_keys(tmp_path):
    path = tmp_path / "bad.npz"
    np.savez(path, action=np.zeros((3, 14)))
    with pytest.raises(RecordingFormatError, match="episode_index"):
        load_recordings(path)


def test_resample_takes_every_kth_sample_or_interpolates():
    t = np.arange(10) / 50.0
    q = np.column_stack([t, 2 * t])
    t_10, q_10 = resample(t, q, 10.0, 50.0)
    np.testing.assert_allclose(t_10, [0.0, 0.1])
    np.testing.assert_allclose(q_10, q[::5])
    t_15, q_15 = resample(t, q, 15.0, 50.0)
    np.testing.assert_allclose(t_15, np.arange(3) / 15.0)
    np.testing.assert_allclose(q_15[:, 1], 2 * t_15)


def test_benchmark_replay_reproduces_the_recorded_outcome(recording):
    bench = SuccessBenchmark(
        "aloha_transfer_cube",
        load_recordings(recording),
        ["replay", "zoh", "linear"],
        200.0,
        factory=simple_factory,
        progress=False,
    )
    try:
        summaries = bench.run(10.0)
    finally:
        bench.close()
    replay = summaries["replay"]
    assert (replay.successes, replay.episodes) == (1, 2)
    assert replay.max_rewards[0] == 4 and replay.max_rewards[1] < 4
    assert all(s.episodes == 2 for s in summaries.values())
    report = report_dict(10.0, 200.0, summaries)
    assert set(report["results"]["zoh"]) >= {"success_rate", "successes", "episodes", "mean_max_reward"}
    assert "replay" in format_table(10.0, 200.0, summaries)


def test_uttg_method_through_the_real_follower_factory_solves_the_task_within_limits(recording):
    """No test-only follower: ``uttg-smooth`` (the default mode) built by ``make_follower`` with the ALOHA's
    actuator groups and Kalman predictor, fed the recording at 25 Hz. The transfer must succeed as the
    recording does (and the miss must not), and every command it sent must be within the robot's limits."""
    from uttg_collect.predict.kalman_predictor import KalmanPredictor
    from uttg_collect.trajectory.generator import OnlineGenerator
    from uttg_collect.trajectory.grouped import GroupedFollower

    bench = SuccessBenchmark("aloha_transfer_cube", load_recordings(recording), ["uttg-smooth"], 200.0, progress=False)
    real_factory = bench.factory
    followers, sent = [], []

    def observed(spec, limits, rate_in, rate_out):
        follower = real_factory(spec, limits, rate_in, rate_out)
        followers.append(follower)
        episode: list[tuple[float, np.ndarray]] = []
        sent.append(episode)
        state = follower.state

        def recorded_state(t):
            out = state(t)
            episode.append((t, out[0].copy()))
            return out

        follower.state = recorded_state
        return follower

    bench.factory = observed
    try:
        summary = bench.run(25.0)["uttg-smooth"]
        limits = bench.limits
    finally:
        bench.close()
    assert (summary.successes, summary.episodes) == (1, 2)
    assert summary.max_rewards[0] == 4 and summary.max_rewards[1] < 4
    assert summary.failures == {}
    # the real factory's product: one generator per actuator group, each with the Kalman predictor
    assert all(isinstance(f, GroupedFollower) for f in followers)
    members = [g for f in followers for g in f.members]
    assert len(members) == 2 * 4 and all(isinstance(g, OnlineGenerator) for g in members)
    assert all(isinstance(g.predictor, KalmanPredictor) for g in members)
    for episode in sent:
        times = np.array([t for t, _ in episode])
        commands = np.array([q for _, q in episode])
        assert len(times) > 200
        assert np.all(commands >= limits.lower - 1e-9) and np.all(commands <= limits.upper + 1e-9)
        v_ratio, _ = assert_within_limits(times, commands, limits)
        assert v_ratio > 0.2  # the transfer moves the arms: the bound is not vacuous


def test_cli_success_with_a_uttg_method(recording, tmp_path):
    """``uttg-evaluate success --methods uttg-fast`` end to end (the CLI's own factory): episode 3 succeeds."""
    out = tmp_path / "fast.json"
    code = evaluate_main(
        [
            "success",
            "--input",
            str(recording),
            "--task",
            "aloha_transfer_cube",
            "--rate-in",
            "10",
            "--rate-out",
            "200",
            "--methods",
            "uttg-fast",
            "--episodes",
            "3",
            "--json",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0
    fast = json.loads(out.read_text())["results"]["uttg-fast"]
    assert (fast["successes"], fast["episodes"], fast["success_rate"]) == (1, 1, 1.0)


def test_cli_writes_json(recording, tmp_path, capsys):
    out = tmp_path / "result.json"
    code = evaluate_main(
        [
            "success",
            "--input",
            str(recording),
            "--task",
            "aloha_transfer_cube",
            "--rate-in",
            "10",
            "--rate-out",
            "200",
            "--methods",
            "replay",
            "--episodes",
            "3",
            "--json",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0
    result = json.loads(out.read_text())
    assert result["rate_in"] == 10.0 and result["rate_out"] == 200.0
    assert result["results"]["replay"]["success_rate"] == 1.0
    assert "replay" in capsys.readouterr().out  # the table, since the JSON went to a file


def test_cli_json_to_stdout_with_two_rates(recording, capsys):
    code = evaluate_main(
        [
            "success",
            "--input",
            str(recording),
            "--task",
            "aloha_transfer_cube",
            "--rate-in",
            "10,5",
            "--methods",
            "replay",
            "--episodes",
            "8",
            "--json",
            "-",
            "--no-progress",
        ]
    )
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    assert [run["rate_in"] for run in result["runs"]] == [10.0, 5.0]
    assert result["runs"][1]["results"]["replay"]["successes"] == 0


def test_cli_video_writes_one_mp4_per_episode(recording, tmp_path):
    import av  # locked (lerobot[dataset]): a plain import, never a skip

    code = evaluate_main(
        [
            "success",
            "--input",
            str(recording),
            "--task",
            "aloha_transfer_cube",
            "--methods",
            "replay",
            "--episodes",
            "8",
            "--video",
            str(tmp_path),
            "--video-size",
            "64x48",
            "--no-progress",
        ]
    )
    assert code == 0
    (video,) = tmp_path.glob("*.mp4")
    with av.open(str(video)) as container:
        frames = sum(1 for _ in container.decode(video=0))
    assert video.name == "replay_ep008.mp4" and frames == len(load_recordings(recording, [8])[0].t)


def test_cli_reports_a_missing_file(tmp_path):
    code = evaluate_main(["success", "--input", str(tmp_path / "none.npz"), "--task", "aloha_transfer_cube"])
    assert code == 2


def test_cli_task_names_match_the_benchmark():
    from uttg_collect.cli.evaluate_success import TASK_NAMES
    from uttg_collect.evaluation.success import TASKS

    assert TASK_NAMES == tuple(TASKS)


def test_franka_recording_replays_to_success(tmp_path):
    from scripted import franka_pick

    from uttg_collect.envs.franka import FrankaEnv

    with FrankaEnv() as env:
        env.reset(seed=2)
        pose = np.array(env.scene_state()["cube_pose"])
        taker = _Taker(env)
        franka_pick(taker, pose, rate=50.0)
    actions = np.array(taker.actions)
    path = tmp_path / "franka.npz"
    np.savez(
        path,
        action=actions,
        episode_index=np.zeros(len(actions), dtype=np.int32),
        episodes=np.array([0]),
        initial_cube_pose=pose[None],
        fps=np.array(50),
    )
    bench = SuccessBenchmark("franka_pick_cube", load_recordings(path), ["replay"], 200.0, progress=False)
    try:
        assert bench.run(10.0)["replay"].successes == 1
        assert bench.limits.names[-1] == "gripper"
    finally:
        bench.close()
