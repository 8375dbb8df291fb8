"""The whole re-record path in this process (1 worker: datatrove runs the task in the launcher).

Slow-marked although it takes ~9 s (most of it importing LeRobot and building the simulation): the default
suite is near its time budget.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow


def test_one_episode_in_process_is_a_recorded_episode_with_provenance(joint_npz: Path, tmp_path: Path, capsys):
    from uttg_collect.cli.rerecord import main
    from uttg_collect.replay.records import load_record

    root = tmp_path / "out"
    argv = ["--input.path", str(joint_npz), "--input.episodes", "[3]", "--dataset.root", str(root), "--no-video"]
    assert main([*argv, "--progress", "false", "--log_level", "WARNING", "--dataset.episode_time_s", "1"]) == 0
    out = capsys.readouterr().out
    assert "episode 0 (source 3): flagged: failed the task" in out and "merged" in out
    record = load_record(root, 0)
    assert record.has_input and record.meta["rerecord"]["source_episode"] == 3
    assert record.meta["rerecord"]["seed"] == 3 and record.meta["outcome"]["frames"] > 0
    session = json.loads((root / "meta" / "uttg" / "session.json").read_text())
    assert session["runs"][0]["config"]["source"]["kind"] == "npz"
