"""Reading source episodes one by one, the plan's shards, the engine settings, the CLI's bad-input exits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.rerecord.conftest import EPISODES, FPS, FRAMES
from uttg_collect.rerecord.errors import RerecordInputError, SourceEpisodeError
from uttg_collect.rerecord.inputs import open_input
from uttg_collect.rerecord.plan import InputSpec, RerecordPlan
from uttg_collect.settings.engine import EngineSettings, EngineSettingsError, SlurmSettings


def _plan(n: int, tasks: int) -> RerecordPlan:
    return RerecordPlan(
        InputSpec(path="x.npz"), "aloha", "aloha_transfer_cube", 50, "t", "local/x", "r", "w", tuple(range(n)), tasks
    )


@pytest.mark.parametrize("n,tasks", [(25, 2), (25, 4), (3, 3), (7, 5), (1, 1)])
def test_shards_are_contiguous_and_cover_every_episode_once(n, tasks):
    plan = _plan(n, tasks)
    shards = [plan.shard(r) for r in range(tasks)]
    assert sum(shards, ()) == tuple(range(n))
    assert max(map(len, shards)) - min(map(len, shards)) <= 1
    assert plan.seed_of(13) == 13  # per source episode, not per task


def test_engine_settings_refuse_what_cannot_work():
    assert EngineSettings(workers=2).task_count(25) == 2
    assert EngineSettings(workers=2, tasks=40).task_count(25) == 25
    assert EngineSettings().parallel == 1 and EngineSettings(executor="slurm", slurm=SlurmSettings("p")).parallel == -1
    with pytest.raises(EngineSettingsError):
        EngineSettings(executor="ray")
    with pytest.raises(EngineSettingsError):
        EngineSettings(workers=0)
    with pytest.raises(EngineSettingsError, match="partition"):
        EngineSettings(executor="slurm")


def test_npz_episodes_come_with_their_stamps(joint_npz: Path):
    reader = open_input(InputSpec(path=str(joint_npz)))
    assert len(reader) == EPISODES
    ep = reader.read(2)
    assert ep.rows.kind == "joints" and ep.rows.q is not None and ep.rows.q.shape == (FRAMES, 14)
    assert ep.rate_hz == pytest.approx(FPS) and ep.finishes
    assert ep.origin["kind"] == "npz"


def test_a_plain_dataset_is_read_from_its_action_column(plain_dataset: Path):
    reader = open_input(InputSpec(root=str(plain_dataset)))
    ep = reader.read(0)
    assert ep.origin["input"] == "action column" and ep.rate_hz == FPS and ep.scene is None
    assert ep.rows.q is not None and len(ep.rows) == FRAMES
    np.testing.assert_allclose(np.diff(ep.rows.stamps), 1 / FPS)


def test_an_unreadable_episode_names_its_index_and_the_others_read(damaged_dataset: Path):
    reader = open_input(InputSpec(root=str(damaged_dataset)))
    with pytest.raises(SourceEpisodeError, match="source episode 1") as info:
        reader.read(1)
    assert info.value.episode == 1
    assert len(reader.read(0).rows) == len(reader.read(2).rows) == FRAMES


def test_bad_input_is_one_error(tmp_path: Path):
    with pytest.raises(RerecordInputError, match="exactly one"):
        open_input(InputSpec())
    with pytest.raises(RerecordInputError, match="no such file"):
        open_input(InputSpec(path=str(tmp_path / "missing.npz")))
    with pytest.raises(RerecordInputError, match="not a LeRobot dataset"):
        open_input(InputSpec(root=str(tmp_path)))


@pytest.mark.parametrize(
    "argv,message",
    [
        ([], "exactly one"),
        (["--input.path", "{npz}", "--input.episodes", "[7]"], "--input.episodes"),
        (["--input.path", "{npz}", "--engine.executor", "ray"], "--engine.executor"),
        (["--input.path", "{npz}", "--robot", "franka"], "--input.source_robot"),
        (["--input.path", "{npz}", "--no_such_flag", "1"], "unrecognized"),
        (["--input.path", "{npz}", "--input.source_robot", "franka"], "end effector"),
        (["--input.repo_id", "nobody/nothing"], "--input.repo_id nobody/nothing"),  # offline, not in the cache
    ],
)
def test_cli_bad_input_exits_2_with_one_line(argv, message, joint_npz: Path, tmp_path: Path, capsys):
    from uttg_collect.cli.rerecord import main

    argv = [a.replace("{npz}", str(joint_npz)) for a in argv] + ["--dataset.root", str(tmp_path / "out")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uttg-rerecord: ") and message in err[0], err
    assert not (tmp_path / "out").exists()


def test_an_existing_output_root_is_refused_before_any_work(joint_npz: Path, tmp_path: Path, capsys):
    from uttg_collect.cli.rerecord import main

    root = tmp_path / "taken"
    root.mkdir()
    (root / "x").write_text("someone's")
    assert main(["--input.path", str(joint_npz), "--dataset.root", str(root), "--no-video"]) == 2
    assert "already exists" in capsys.readouterr().err
    assert not root.with_name("taken.work").exists()


def test_retargeting_turns_joints_into_tcp_poses(joint_npz: Path):
    from uttg_collect.rerecord.inputs import prepared

    spec = InputSpec(path=str(joint_npz), source_robot="aloha", rate_hz=25)
    ep = prepared(open_input(spec).read(0), spec, "franka")
    assert ep.rows.kind == "poses" and ep.rows.poses is not None and ep.rows.poses.shape[1:] == (2, 4, 4)
    assert ep.rows.gripper is not None and ep.rows.gripper.shape[1] == 2 and ep.rate_hz == 25


def test_the_slurm_executor_takes_the_same_step(tmp_path: Path):
    import pickle

    from datatrove.executor import SlurmPipelineExecutor

    from uttg_collect.distributed.executors import make_executor
    from uttg_collect.rerecord.datatrove_step import RerecordShardStep

    step = RerecordShardStep(_plan(25, 8))
    assert pickle.loads(pickle.dumps(step)).plan == step.plan  # what every task receives
    engine = EngineSettings(executor="slurm", workers=4, tasks=8, slurm=SlurmSettings(partition="cpu"))
    executor = make_executor([step], 8, engine, tmp_path / "logs")
    assert isinstance(executor, SlurmPipelineExecutor)
    assert executor.world_size == 8 and executor.partition == "cpu" and executor.workers == 4


def test_slurm_without_sbatch_is_one_line(joint_npz: Path, tmp_path: Path, capsys, monkeypatch):
    from uttg_collect.cli.rerecord import main

    monkeypatch.setenv("PATH", str(tmp_path))  # no sbatch
    argv = ["--input.path", str(joint_npz), "--dataset.root", str(tmp_path / "out"), "--no-video"]
    assert main([*argv, "--engine.executor", "slurm", "--engine.slurm.partition", "cpu"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sbatch not found" in err[0], err
    script = (tmp_path / "out.work" / "datatrove" / "shards" / "launch_script.slurm").read_text()
    assert "#SBATCH --partition=cpu" in script and "launch_pickled_pipeline" in script


def test_the_launcher_keeps_its_thread_settings(monkeypatch):
    import os

    from uttg_collect.distributed.threads import THREAD_VARS, single_threaded_env

    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.setenv("MKL_NUM_THREADS", "3")
    with single_threaded_env():  # what the forkserver (and so every local worker) starts with
        assert all(os.environ[name] == "1" for name in THREAD_VARS)
    assert "OMP_NUM_THREADS" not in os.environ and os.environ["MKL_NUM_THREADS"] == "3"
