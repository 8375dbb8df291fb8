"""``uttg-replay`` on a dataset written by ``uttg-record``: the three command sources, video, bad input."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import pytest

from tests.replay.conftest import JERKY
from uttg_collect.cli.replay import main


def _replay(root: Path, tmp_path: Path, *args: str) -> dict:
    out = tmp_path / "replay.json"
    assert main(["--root", str(root), "--json", str(out), "--log-level", "WARNING", *args]) == 0
    return json.loads(out.read_text())


def test_command_stream_reproduces_the_recording(recorded_dataset: Path, tmp_path: Path) -> None:
    report = _replay(recorded_dataset, tmp_path, "--episode", "0", "--source", "command")
    assert report["replayed"]["frames"] == report["recorded"]["frames"] == 100
    assert report["state_deviation"]["rms_arm"] < 1e-5  # float32 rounding of the stored stream only
    assert report["replayed"]["success"] == report["recorded"]["success"]


def test_actions_interpolated_with_video(recorded_dataset: Path, tmp_path: Path) -> None:
    import av

    video = tmp_path / "ep1.mp4"
    report = _replay(recorded_dataset, tmp_path, "--episode", "1", "--video", str(video))
    assert report["source"] == "action" and report["interpolation"] == "linear"
    assert report["state_deviation"]["rms_arm"] < 5e-3  # the smooth command is rebuilt from 50 fps samples
    assert set(report["state_deviation"]["per_joint"]) >= {"left_waist", "right_gripper"}
    held = _replay(recorded_dataset, tmp_path, "--episode", "1", "--hold")
    assert held["state_deviation"]["rms_arm"] > report["state_deviation"]["rms_arm"]
    with av.open(str(video)) as container:
        stream = container.streams.video[0]
        assert (stream.width, stream.height) == (64, 48)
        assert sum(1 for _ in container.decode(stream)) == 100


def test_input_through_the_recorded_method_reproduces_the_episode(recorded_dataset: Path, tmp_path: Path) -> None:
    report = _replay(recorded_dataset, tmp_path, "--episode", "0", "--source", "input")
    assert report["method"] == "uttg-smooth" and report["replayed"]["input_samples"] == 50
    assert report["action_deviation"]["max_arm"] < 1e-5 and report["state_deviation"]["rms_arm"] < 1e-5


def test_input_through_another_method_and_rate(recorded_dataset: Path, tmp_path: Path) -> None:
    report = _replay(
        recorded_dataset,
        tmp_path,
        "--episode",
        str(JERKY),
        "--source",
        "input",
        "--method",
        "uttg-smooth",
        "--rate-in",
        "10",
    )
    assert report["rate_in"] == 10 and report["recorded"]["method"] == "zoh"
    # zoh's steps were recorded as the output guard sent them (within the limits), still 3x rougher
    assert report["command_metrics"]["jerk_rms"] < report["recorded_metrics"]["jerk_rms"] / 2.5
    assert report["state_deviation"]["rms_arm"] > 1e-3  # a different trajectory, measured against the recording


def test_input_mode_needs_the_raw_input(dataset_copy: Path, tmp_path: Path, caplog, capsys) -> None:
    (dataset_copy / "meta" / "uttg" / "episodes" / "episode_000001.npz").unlink()
    with caplog.at_level(logging.ERROR):
        assert main(["--root", str(dataset_copy), "--episode", "1", "--source", "input"]) == 2
    said = caplog.text + capsys.readouterr().err
    assert "no raw operator input" in said and "uttg-collect >= 0.1.0" in said
    report = _replay(dataset_copy, tmp_path, "--episode", "1", "--source", "action")  # the scene is still known
    assert report["replayed"]["frames"] == 100


@pytest.mark.parametrize("case", ["not_a_dataset", "no_record", "bad_episode", "corrupt_parquet"])
def test_bad_input_messages(case: str, dataset_copy: Path, tmp_path: Path, caplog, capsys) -> None:
    root, episode, code, expected = dataset_copy, "0", 2, ""
    if case == "not_a_dataset":
        root = tmp_path / "nothing"
        root.mkdir()
        expected = "is not a LeRobot dataset"
    elif case == "no_record":
        (dataset_copy / "meta" / "uttg" / "episodes" / "episode_000000.json").unlink()
        expected = "episode 0 has no UTTG record (meta/uttg/episodes/episode_000000.json)"
    elif case == "bad_episode":
        episode, expected = "7", "episode 7 does not exist"
    else:
        (dataset_copy / "data" / "chunk-000" / "file-000.parquet").write_bytes(b"\0" * 64)
        code, expected = 1, "episode 0: data/chunk-000/file-000.parquet: unreadable parquet"
    with caplog.at_level(logging.ERROR):
        assert main(["--root", str(root), "--episode", episode]) == code
    assert expected in caplog.text + capsys.readouterr().err
