"""Repair after a crash: the debris of an interrupted save is removed and every committed episode kept."""

from __future__ import annotations

import json

import pytest

from tests.dataset.conftest import add_episode, load
from uttg_collect.dataset.episode_store import episode_paths, list_episode_records
from uttg_collect.dataset.errors import DatasetRecoveryError
from uttg_collect.dataset.recovery import repair
from uttg_collect.dataset.writer import DatasetRecorder


@pytest.fixture
def two_episodes(spec_factory):
    spec = spec_factory()
    recorder = DatasetRecorder(spec)
    add_episode(recorder, 10, 0.0)
    add_episode(recorder, 10, 1.0)
    recorder.close()
    return spec


def _crash_debris(root) -> None:
    """What a SIGKILL in the middle of saving episode 2 can leave behind."""
    (root / "data/chunk-000/file-002.parquet").write_bytes(b"PAR1" + b"\0" * 100)  # no footer
    (root / "videos/observation.images.top/chunk-000/file-002.mp4").write_bytes(b"\0" * 50)
    (root / "meta/episodes/chunk-000/file-002.parquet").write_bytes(b"PAR1 torn")
    (root / "tmpk3j2/").mkdir()
    (root / "tmpk3j2/observation.images.top_streaming.mp4").write_bytes(b"\0" * 10)
    info = json.loads((root / "meta/info.json").read_text())
    info.update(total_episodes=3, total_frames=info["total_frames"] + 10)
    (root / "meta/info.json").write_text(json.dumps(info))
    for path in episode_paths(root, 2):
        path.write_bytes(b"{}")


def test_clean_root_is_left_alone(two_episodes) -> None:
    report = repair(two_episodes.root)
    assert not report.changed and report.episodes == 2 and report.frames == 20


def test_crash_debris_is_removed_and_the_committed_episodes_load(two_episodes) -> None:
    root = two_episodes.root
    _crash_debris(root)
    report = repair(root)
    assert report.changed and report.episodes == 2 and report.frames == 20
    assert "data/chunk-000/file-002.parquet" in report.removed and not (root / "tmpk3j2").exists()
    assert list_episode_records(root) == [0, 1]
    ds = load(root)
    assert ds.num_episodes == 2 and len(ds) == 20 and ds[19]["frame_index"] == 9
    assert repair(root).changed is False  # idempotent
    recorder = DatasetRecorder(two_episodes, resume=True)  # and recording continues
    assert add_episode(recorder, 4, 2.0) == 2
    recorder.close()
    assert load(root).num_episodes == 3


def test_torn_info_json_is_restored_from_the_backup(two_episodes) -> None:
    root = two_episodes.root
    (root / "meta/info.json").write_text('{"codebase_version": "v3.0", "fea')
    assert repair(root).episodes == 2
    assert load(root).num_episodes == 2


def test_unrecoverable_root_says_so(tmp_path) -> None:
    (tmp_path / "meta").mkdir()
    with pytest.raises(DatasetRecoveryError, match="not a recoverable dataset"):
        repair(tmp_path)
