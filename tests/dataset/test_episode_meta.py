"""EpisodeMeta: the per-episode metadata file round-trips, and files older than the version field still read."""

from __future__ import annotations

import json

import numpy as np
import pytest

from uttg_collect.dataset.episode_meta import EpisodeMeta, EpisodeMetaError
from uttg_collect.dataset.episode_store import episode_paths, load_episode_record, write_episode_record


def _meta() -> EpisodeMeta:
    return EpisodeMeta(
        task="t",
        robot="aloha",
        env="aloha_transfer_cube",
        mode="smooth",
        predict=True,
        method="uttg-smooth",
        clock="sim",
        rates={"output_hz": 200.0},
        scene={"seed": 3},
        outcome={"success": True},
        extra={"added_later": 1},
    )


def test_round_trip_through_json_keeps_every_key():
    meta = _meta()
    text = json.dumps(meta.to_json())
    assert EpisodeMeta.from_json(json.loads(text)) == meta
    assert json.loads(text)["schema"] == "uttg_collect.episode/1" and json.loads(text)["added_later"] == 1


def test_a_file_written_before_the_version_field_reads_as_version_1():
    old = {"task": "t", "robot": "franka", "method": "linear", "outcome": {"success": False}}
    meta = EpisodeMeta.from_json(old)
    assert meta.version == 1 and meta.robot == "franka" and meta.extra == {}


def test_a_newer_or_foreign_schema_is_refused():
    with pytest.raises(EpisodeMetaError, match="newer"):
        EpisodeMeta.from_json({"schema": "uttg_collect.episode/9"})
    with pytest.raises(EpisodeMetaError, match="not an episode record"):
        EpisodeMeta.from_json({"schema": "uttg_collect.session/1"})


def test_writer_and_reader_use_it(tmp_path):
    write_episode_record(tmp_path, 4, _meta(), {"frame_t": np.zeros(2)})
    record = load_episode_record(tmp_path, 4)
    assert EpisodeMeta.from_json(record.meta) == EpisodeMeta(**{**_meta().__dict__, "episode_index": 4})
    json_path, _ = episode_paths(tmp_path, 4)
    raw = json.loads(json_path.read_text())
    del raw["schema"]  # as written before the field existed
    json_path.write_text(json.dumps(raw))
    assert load_episode_record(tmp_path, 4).meta["method"] == "uttg-smooth"
