"""LeRobot v3 datasets written one committed episode at a time, with UTTG records next to them."""

from __future__ import annotations

import errno

import numpy as np
import pytest

from tests.dataset.conftest import add_episode, load
from uttg_collect.dataset.episode_store import list_episode_records, load_episode_record, read_commit
from uttg_collect.dataset.errors import DatasetExistsError, DatasetIncompatibleError, DatasetWriteError
from uttg_collect.dataset.recovery import repair
from uttg_collect.dataset.writer import DatasetRecorder


def test_episodes_load_with_lerobot_and_carry_uttg_records(spec_factory) -> None:
    spec = spec_factory()
    recorder = DatasetRecorder(spec)
    assert add_episode(recorder, 12, 0.0) == 0
    add_episode(recorder, 5, 1.0, save=False)
    recorder.discard_episode()  # a re-recorded attempt leaves no trace
    assert add_episode(recorder, 8, 2.0) == 1
    recorder.close()
    ds = load(spec.root)
    assert ds.num_episodes == 2 and len(ds) == 20
    item = ds[12]
    assert item["episode_index"] == 1 and item["frame_index"] == 0
    assert np.allclose(item["observation.state"].numpy(), 2.0) and item["action"].shape == (14,)
    assert tuple(item["observation.images.top"].shape) == (3, 48, 64)
    assert ds.meta.video_keys == ["observation.images.top"] and ds.fps == 20
    assert list_episode_records(spec.root) == [0, 1]
    record = load_episode_record(spec.root, 1)
    assert record.meta["scene"]["seed"] == 2 and record.meta["schema"] == "uttg_collect.episode/1"
    assert len(record.arrays["frame_t"]) == 8
    assert read_commit(spec.root) == {"episodes": 2, "frames": 20}


def test_existing_root_is_refused_without_resume(spec_factory) -> None:
    spec = spec_factory()
    spec.root.mkdir(parents=True)
    (spec.root / "something").write_text("x")
    with pytest.raises(DatasetExistsError, match="--resume true"):
        DatasetRecorder(spec)


def test_resume_continues_and_checks_compatibility(spec_factory) -> None:
    spec = spec_factory()
    recorder = DatasetRecorder(spec)
    add_episode(recorder, 6, 0.0)
    recorder.close()
    resumed = DatasetRecorder(spec, resume=True)
    assert resumed.next_index == 1
    assert add_episode(resumed, 7, 1.0) == 1
    resumed.close()
    assert load(spec.root).num_episodes == 2
    with pytest.raises(DatasetIncompatibleError, match="fps"):
        DatasetRecorder(spec_factory(fps=30), resume=True)
    with pytest.raises(DatasetIncompatibleError, match="features"):
        DatasetRecorder(spec_factory(cameras=("top", "wrist")), resume=True)


def test_write_error_stops_with_the_path_and_keeps_saved_episodes(spec_factory, monkeypatch) -> None:
    spec = spec_factory()
    recorder = DatasetRecorder(spec)
    add_episode(recorder, 6, 0.0)

    def disk_full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(type(recorder._ds), "save_episode", disk_full)
    with pytest.raises(DatasetWriteError, match=str(spec.root)) as info:
        add_episode(recorder, 6, 1.0)
    assert "1 episode(s) saved before are intact" in str(info.value) and "--resume true" in str(info.value)
    recorder.close()  # a broken recorder does not flush half an episode
    monkeypatch.undo()
    report = repair(spec.root)
    assert report.episodes == 1
    assert load(spec.root).num_episodes == 1
