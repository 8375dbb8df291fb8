"""``uttg-rerecord`` end to end on the small inputs: sharded runs equal the one-task run, resume, bad episodes.

Slow (worker processes import the whole stack, each episode builds its simulation): ~1-2 min on 2 cores.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.rerecord.conftest import EPISODES

pytestmark = pytest.mark.slow

COMMON = ["--no-video", "--progress", "false", "--log_level", "WARNING", "--dataset.episode_time_s", "1"]


def _rerecord(argv: list[str], common: list[str] = COMMON) -> int:
    from uttg_collect.cli.rerecord import main

    return main([*argv, *common])


def _provenance(root: Path) -> dict:
    return json.loads((root / "meta" / "uttg" / "rerecord.json").read_text())


def test_two_and_four_tasks_merge_to_the_one_task_dataset(joint_npz: Path, tmp_path: Path, capsys):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from uttg_collect.rerecord.compare import compare_datasets

    roots = {}
    for workers, tasks in ((1, 1), (2, 2), (2, 4)):
        root = roots[tasks] = tmp_path / f"t{tasks}"
        argv = ["--input.path", str(joint_npz), "--dataset.root", str(root)]
        assert _rerecord([*argv, "--engine.workers", str(workers), "--engine.tasks", str(tasks)]) == 0
    out = capsys.readouterr().out
    assert "task  episodes" in out and "merged" in out
    for tasks in (2, 4):
        assert compare_datasets(roots[1], roots[tasks]) == []
    ds = LeRobotDataset("local/x", root=roots[4], video_backend="pyav")
    assert ds.meta.total_episodes == EPISODES
    record = json.loads((roots[4] / "meta" / "uttg" / "episodes" / "episode_000002.json").read_text())
    assert record["rerecord"]["source_episode"] == 2 and record["rerecord"]["seed"] == 2
    assert [e["source_episode"] for e in _provenance(roots[4])["episodes"]] == list(range(EPISODES))
    # a re-run resumes: every shard and the merge are done, nothing is recorded again
    shard = roots[4].with_name("t4.work") / "shards" / "shard_00000.shard.json"
    before = shard.stat().st_mtime_ns
    argv = ["--input.path", str(joint_npz), "--dataset.root", str(roots[4])]
    assert _rerecord([*argv, "--engine.workers", "2", "--engine.tasks", "4"]) == 0
    assert shard.stat().st_mtime_ns == before
    assert "nothing left to do" in capsys.readouterr().out
    # ... but not with other settings
    assert _rerecord([*argv, "--engine.workers", "2", "--engine.tasks", "2"]) == 2


def test_a_plain_dataset_with_a_damaged_episode(damaged_dataset: Path, tmp_path: Path, capsys):
    from uttg_collect.replay.dataset import RecordedDataset

    root = tmp_path / "out"
    argv = ["--input.root", str(damaged_dataset), "--dataset.root", str(root), "--engine.workers", "2"]
    assert _rerecord(argv) == 1  # one source episode could not be re-recorded
    out = capsys.readouterr().out
    assert "source episode 1: FAILED" in out
    prov = _provenance(root)
    assert [e["source_episode"] for e in prov["episodes"]] == [0, 2, 3]
    assert [f["source_episode"] for f in prov["failed"]] == [1]
    assert RecordedDataset(root).num_episodes == 3
    # the home pose barely moved: the transfer-cube task fails, and every such episode is flagged, not dropped
    assert set(prov["flagged"]) == {"0", "1", "2"}
    assert "flagged: failed the task" in out


def test_evaluate_dataset_sharded_gives_the_same_report(plain_dataset: Path, tmp_path: Path):
    from uttg_collect.cli.evaluate import main

    reports = []
    for name, extra in (("one", []), ("two", ["--workers", "2"]), ("four", ["--workers", "2", "--tasks", "4"])):
        out = tmp_path / name
        assert main(["dataset", "--root", str(plain_dataset), "--out", str(out), "--no-progress", *extra]) == 0
        reports.append(json.loads((out / "report.json").read_text()))
    assert reports[0] == reports[1] == reports[2]
    assert reports[0]["summary"]["episodes"] == EPISODES


def test_a_uttg_dataset_re_recorded_with_its_own_settings_is_reproduced(tmp_path: Path):
    """The raw operator input of a recorded episode (pose input through IK), re-recorded with the recorded
    method and scene, gives the recorded frames back: a re-recorded episode is a recorded one."""
    import numpy as np

    from uttg_collect.cli.record import main as record
    from uttg_collect.replay.dataset import RecordedDataset

    source = tmp_path / "src"
    common = ["--dataset.episode_time_s", "1.5", "--progress", "false", "--log_level", "WARNING"]
    assert (
        record(["--dataset.root", str(source), "--dataset.num_episodes", "1", "--dataset.video", "false", *common]) == 0
    )
    out = tmp_path / "re"
    assert _rerecord(["--input.root", str(source), "--dataset.root", str(out), "--no-video"], common) == 0
    a, b = RecordedDataset(source).read_frames(0), RecordedDataset(out).read_frames(0)
    assert len(a.action) == len(b.action)
    np.testing.assert_array_equal(a.action, b.action)
    np.testing.assert_array_equal(a.state, b.state)
    assert _provenance(out)["episodes"][0]["source_episode"] == 0


def test_joint_input_retargeted_through_fk_and_ik(joint_npz: Path, tmp_path: Path):
    """``--input.source_robot``: the joints become TCP poses (the source robot's FK) that the target's IK
    follows; on the same robot the arm ends where the source joints went."""
    import numpy as np

    from tests.rerecord.conftest import joint_episodes
    from uttg_collect.replay.dataset import RecordedDataset
    from uttg_collect.replay.records import load_record

    root = tmp_path / "ik"
    argv = ["--input.path", str(joint_npz), "--input.episodes", "[3]", "--input.source_robot", "aloha"]
    assert _rerecord([*argv, "--dataset.root", str(root)]) == 0
    record = load_record(root, 0)
    assert record.input_kind == "poses" and record.meta["rerecord"]["input_kind"] == "poses"
    assert record.meta["ik"]["pos_err_mm_p95"] < 5.0
    action = RecordedDataset(root).read_frames(0).action
    source = joint_episodes()[3]
    arm = [7, 8, 9, 10, 11, 12]  # the right arm, the one that moves
    assert np.abs(action[-1, arm] - source[-1, arm]).max() < 0.05
