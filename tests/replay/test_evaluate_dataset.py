"""``uttg-evaluate dataset`` on a dataset written by ``uttg-record``: flags, report files, damage, filtered copy."""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path

import pytest

from tests.replay.conftest import JERKY
from uttg_collect.cli.evaluate import main

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _evaluate(root: Path, out: Path, *extra: str) -> tuple[int, dict]:
    code = main(["dataset", "--root", str(root), "--out", str(out), "--no-progress", *extra])
    report = json.loads((out / "report.json").read_text()) if (out / "report.json").is_file() else {}
    return code, report


def _episode(report: dict, index: int) -> dict:
    return next(e for e in report["episodes"] if e["episode"] == index)


@pytest.fixture(scope="module")
def evaluated(recorded_dataset: Path, tmp_path_factory) -> tuple[Path, int, dict]:
    """The report of the intact dataset, shared by the tests that only read it."""
    out = tmp_path_factory.mktemp("report")
    code, report = _evaluate(recorded_dataset, out)
    return out, code, report


def test_report_flags_the_jerky_episode(evaluated: tuple[Path, int, dict]) -> None:
    out, code, report = evaluated
    assert code == 0
    assert report["summary"]["episodes"] == 3 and report["summary"]["readable"] == 3
    jerky = report["flagged"][str(JERKY)]
    assert any("jerk RMS outlier" in r for r in jerky)
    assert any("output guard acted" in r for r in jerky)  # zoh steps: the guard held them to the limits
    for smooth in (0, 1):  # flagged only because 2 s episodes cannot finish the task
        assert not any("outlier" in r for r in report["flagged"][str(smooth)])
        assert any("task failed" in r for r in report["flagged"][str(smooth)])
    assert report["worst_episode"] == JERKY
    ep0, ep2 = _episode(report, 0), _episode(report, JERKY)
    assert ep0["command_source"] == "recorded" and ep0["ik_pos_err_mm_p95"] > 0  # pose input through IK
    assert ep0["input_samples"] == ep0["input_accepted"] > 0 and ep0["input_dropped"] == 0
    # zoh ignores the limits; what was sent kept them because the output guard acted
    assert ep0["limit_violations_command"] == 0 and ep2["limit_violations_command"] == 0
    assert ep0["guard_acted"] == 0 and ep2["guard_acted"] > 0 and ep0["command_underruns"] == 0
    assert "ik_pos_err_mm_p95" not in ep2  # joint input: no IK
    assert ep2["action_jerk_rms"] > 1.5 * ep0["action_jerk_rms"]
    assert ep0["video_frames"] == {"observation.images.top": 100}
    for name in ("worst_episode.png", "histograms.png", "episodes_overview.png"):
        assert (out / name).read_bytes()[:8] == PNG_MAGIC
    markdown = (out / "report.md").read_text()
    assert "## Flagged episodes" in markdown and "jerk RMS outlier" in markdown and "--drop-flagged" in markdown


def test_drop_flagged_writes_a_copy_lerobot_loads(recorded_dataset: Path, tmp_path: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    out_root = tmp_path / "filtered"
    code, report = _evaluate(recorded_dataset, tmp_path / "rep", "--keep-failed", "--drop-flagged", str(out_root))
    assert code == 0 and list(report["flagged"]) == [str(JERKY)]
    copy = LeRobotDataset("local/filtered", root=out_root, video_backend="pyav")
    assert copy.num_episodes == 2 and len(copy) == 200
    assert tuple(copy[150]["observation.images.top"].shape) == (3, 48, 64)
    records = sorted(p.name for p in (out_root / "meta" / "uttg" / "episodes").glob("*.json"))
    assert records == ["episode_000000.json", "episode_000001.json"]
    moved = json.loads((out_root / "meta" / "uttg" / "episodes" / "episode_000001.json").read_text())
    assert moved["episode_index"] == 1 and moved["filtered_from"]["episode_index"] == 1
    code, again = _evaluate(out_root, tmp_path / "rep2", "--keep-failed", "--skip-video-check")
    assert code == 0 and again["flagged"] == {}  # too few episodes left for outliers, none damaged


def test_damaged_files_are_named_and_the_rest_is_evaluated(dataset_copy: Path, tmp_path: Path, caplog) -> None:
    (dataset_copy / "data" / "chunk-000" / "file-001.parquet").write_bytes(b"not a parquet file")
    video = dataset_copy / "videos" / "observation.images.top" / "chunk-000" / "file-000.mp4"
    video.write_bytes(video.read_bytes()[: video.stat().st_size // 3])
    (dataset_copy / "meta" / "uttg" / "episodes" / "episode_000002.npz").write_bytes(b"garbage")
    with caplog.at_level(logging.ERROR):
        code, report = _evaluate(dataset_copy, tmp_path / "rep")
    assert code == 1  # some episode unreadable, report written anyway
    ep0, ep1, ep2 = (_episode(report, i) for i in range(3))
    assert not ep1["readable"] and any("episode 1: data/chunk-000/file-001.parquet" in p for p in ep1["problems"])
    assert ep0["readable"] and any(
        "episode 0: videos/observation.images.top/chunk-000/file-000.mp4" in p for p in ep0["problems"]
    )
    assert any("episode_000002.npz is unreadable" in p for p in ep2["problems"])
    assert ep2["action_jerk_rms"] > 0  # the LeRobot columns of episode 2 still evaluated
    assert any(r.startswith("unreadable") for r in report["flagged"]["1"])
    assert any(r.startswith("damaged") for r in report["flagged"]["0"])
    assert "file-001.parquet" in caplog.text
    assert (tmp_path / "rep" / "report.md").is_file()


def test_drop_flagged_works_around_an_unreadable_data_file(dataset_copy: Path, tmp_path: Path, caplog) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    (dataset_copy / "data" / "chunk-000" / "file-001.parquet").write_bytes(b"not a parquet file")
    out_root = tmp_path / "filtered"
    with caplog.at_level(logging.WARNING):
        code, report = _evaluate(
            dataset_copy, tmp_path / "rep", "--keep-failed", "--skip-video-check", "--drop-flagged", str(out_root)
        )
    assert code == 1 and "1" in report["flagged"]
    assert "copying from its metadata instead" in caplog.text  # LeRobot itself cannot open the damaged root
    copy = LeRobotDataset("local/filtered", root=out_root, video_backend="pyav")
    assert copy.num_episodes == 3 - len(report["flagged"])


def test_not_a_dataset_says_what_is_missing(tmp_path: Path, capsys) -> None:
    (tmp_path / "empty").mkdir()
    assert main(["dataset", "--root", str(tmp_path / "empty"), "--out", str(tmp_path / "rep")]) == 2
    err = capsys.readouterr().err
    assert "is not a LeRobot dataset" in err and "meta/info.json is missing" in err and "uttg-record" in err


def test_without_uttg_records_only_lerobot_columns_are_evaluated(dataset_copy: Path, tmp_path: Path) -> None:
    shutil.rmtree(dataset_copy / "meta" / "uttg")
    code, report = _evaluate(dataset_copy, tmp_path / "rep", "--skip-video-check")
    assert code == 0
    assert any("no UTTG record" in note for note in report["notes"])
    ep2 = _episode(report, JERKY)
    assert ep2["action_jerk_rms"] > 0 and "success" not in ep2 and "latency_ms" not in ep2
    assert any("jerk RMS outlier" in r for r in report["flagged"][str(JERKY)])


def test_command_stream_is_regenerated_from_the_raw_input_when_absent(
    evaluated: tuple[Path, int, dict], dataset_copy: Path, tmp_path: Path
) -> None:
    import numpy as np

    npz = dataset_copy / "meta" / "uttg" / "episodes" / "episode_000000.npz"
    with np.load(npz) as data:
        arrays = {k: data[k] for k in data.files if not k.startswith("command_")}
    np.savez(npz.with_suffix(".tmp.npz"), **arrays)
    npz.with_suffix(".tmp.npz").replace(npz)
    original = evaluated[2]
    _, report = _evaluate(dataset_copy, tmp_path / "rep1", "--skip-video-check")
    before, after = _episode(original, 0), _episode(report, 0)
    assert after["command_source"] == "regenerated"
    assert after["command_jerk_rms"] == pytest.approx(before["command_jerk_rms"], rel=1e-3)
    assert after["latency_ms"] == pytest.approx(before["latency_ms"], abs=1)
