"""A complete, successful ALOHA transfer recorded by ``uttg-record``: replays keep the success, the report keeps
the episode (slow: ~11 s of simulated teleoperation through IK)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.replay.conftest import _record

pytestmark = pytest.mark.slow


def test_successful_episode_replays_successfully_and_is_not_flagged(tmp_path: Path) -> None:
    from uttg_collect.cli.evaluate import main as evaluate
    from uttg_collect.cli.replay import main as replay

    root = tmp_path / "ds"
    _record(
        [
            "--dataset.root",
            str(root),
            "--dataset.num_episodes",
            "1",
            "--sim.width",
            "64",
            "--sim.height",
            "48",
            "--dataset.vcodec",
            "h264",
            "--progress",
            "false",
            "--log_level",
            "WARNING",
        ]
    )
    for source in ("input", "action"):
        out = tmp_path / f"{source}.json"
        assert replay(["--root", str(root), "--source", source, "--json", str(out)]) == 0
        report = json.loads(out.read_text())
        assert report["recorded"]["success"] is True and report["replayed"]["success"] is True, source
    assert evaluate(["dataset", "--root", str(root), "--out", str(tmp_path / "rep"), "--no-progress"]) == 0
    summary = json.loads((tmp_path / "rep" / "report.json").read_text())
    assert summary["summary"]["success_rate"] == 1.0 and summary["flagged"] == {}
