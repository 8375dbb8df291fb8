"""``uttg-record`` end to end: defaults, presets, modes, a dataset LeRobot loads, refusals, SIGTERM."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from tests.cli.recording import SMALL, record_until_signalled
from tests.cli.recording import load_dataset as _load
from uttg_collect.cli.record import main, parse_config
from uttg_collect.cli.record_config import RecordConfig, resolve
from uttg_collect.methods import PRESETS, parse_method
from uttg_collect.settings import GeneratorSettings, GeneratorSettingsError

os.environ.setdefault("HF_HUB_OFFLINE", "1")
REPO = Path(__file__).resolve().parents[2]


def test_no_argument_defaults() -> None:
    cfg = parse_config([])
    res = resolve(cfg, live_source=False)
    assert (cfg.robot, res.env, cfg.source.type, res.clock) == ("aloha", "aloha_transfer_cube", "scripted", "sim")
    assert cfg.dataset.num_episodes == 3 and res.fps == 50 and res.cameras == ["top"]
    assert res.root.parts[:2] == ("outputs", "datasets") and res.method == "uttg-smooth"
    assert not cfg.dataset.push_to_hub


def test_presets_and_flags() -> None:
    cfg = parse_config(
        [
            "--config",
            str(REPO / "configs/record_franka.yaml"),
            "--dataset.num_episodes",
            "2",
            "--source.noise.drift_mm",
            "0.5",
            "--generator.mode",
            "precise",
            "--generator.predict",
            "false",
        ]
    )
    res = resolve(cfg, live_source=False)
    assert cfg.robot == "franka" and res.fps == 30 and res.cameras == ["front", "wrist"]
    assert cfg.dataset.num_episodes == 2 and cfg.source.noise.drift_mm == 0.5
    assert res.method == "uttg-precise"
    aloha = parse_config(["--config", str(REPO / "configs/record_aloha.yaml")])
    assert aloha.robot == "aloha" and aloha.dataset.fps == 50
    replay = parse_config(["--source.type", "replay", "--source.path", "x.npz", "--source.delay_ms", "40"])
    assert replay.source.type == "replay" and replay.source.delay_ms == 40


def method_for(mode: str, predict: bool) -> str:
    return GeneratorSettings(mode=mode, predict=predict).method_spec()


def test_modes_map_to_methods() -> None:
    assert [method_for(m, True) for m in ("smooth", "fast", "precise", "rapid")] == [
        "uttg-smooth",
        "uttg-fast",
        "uttg-precise+kf",
        "uttg-rapid+kf",
    ]
    assert method_for("rapid", False) == "uttg-rapid"
    assert method_for("smooth", False).startswith("uttg-rapid") and "+kf" not in method_for("fast", False)
    assert parse_method(method_for("smooth", False)) == PRESETS["uttg-smooth"].without_predictor()
    assert GeneratorSettings(mode="fast", method="zoh").method_spec() == "zoh"  # a method overrides the mode
    from uttg_collect.cli.record_config import RecordConfigError

    with pytest.raises(GeneratorSettingsError, match="generator.mode"):
        method_for("turbo", True)
    with pytest.raises(GeneratorSettingsError, match="generator.rate_out"):
        GeneratorSettings(rate_out=0)
    with pytest.raises(GeneratorSettingsError, match="generator.realtime must be true or false"):
        GeneratorSettings(realtime="yes")  # type: ignore[arg-type]
    with pytest.raises(RecordConfigError, match="--dataset.root"):
        resolve(RecordConfig(resume=True), live_source=False)


def test_record_writes_a_dataset_lerobot_loads(tmp_path, capsys) -> None:
    root = tmp_path / "aloha"
    code = main(["--dataset.root", str(root), "--dataset.num_episodes", "2", "--dataset.episode_time_s", "2", *SMALL])
    assert code == 0
    assert str(root) in capsys.readouterr().out
    ds = _load(root)
    assert ds.num_episodes == 2 and len(ds) == 200  # 2 episodes x 2 s x 50 fps
    assert ds.meta.video_keys == ["observation.images.top"]
    for key in ("action", "observation.state"):
        assert ds.features[key]["shape"] in ((14,), [14]) and ds.features[key]["names"][0] == "left_waist"
    item = ds[150]
    assert item["episode_index"] == 1 and tuple(item["observation.images.top"].shape) == (3, 48, 64)
    assert item["task"].startswith("Pick up the cube")
    from uttg_collect.dataset.episode_store import load_episode_record

    record = load_episode_record(root, 1)
    assert record.meta["mode"] == "smooth" and record.meta["method"] == "uttg-smooth"
    assert record.meta["rates"]["dataset_fps"] == 50 and record.meta["scene"]["seed"] == 1
    assert record.meta["software"]["packages"]["lerobot"] == "0.6.1" and record.meta["software"]["uttg_collect"]
    assert sorted(j for group in record.meta["actuator_groups"] for j in group) == list(range(14))
    assert record.arrays["input_pose"].shape[1:] == (2, 4, 4) and len(record.arrays["frame_t"]) == 100


def test_existing_root_is_refused(tmp_path) -> None:
    root = tmp_path / "taken"
    root.mkdir()
    (root / "file").write_text("x")
    assert main(["--dataset.root", str(root), *SMALL]) == 2  # a bad --dataset.root: refused before anything runs
    assert (root / "file").read_text() == "x"


def test_sigterm_discards_the_episode_and_finalizes(tmp_path) -> None:
    root = tmp_path / "term"
    code = record_until_signalled(root, 1.5, lambda: os.kill(os.getpid(), signal.SIGTERM))
    assert code == 130
    ds = _load(root)  # no repair needed after SIGTERM
    assert ds.num_episodes >= 1 and len(ds) == 10 * ds.num_episodes


def test_franka_recording(tmp_path) -> None:
    root = tmp_path / "franka"
    code = main(
        [
            "--robot",
            "franka",
            "--dataset.root",
            str(root),
            "--dataset.num_episodes",
            "1",
            "--dataset.episode_time_s",
            "1.5",
            *SMALL,
        ]
    )
    assert code == 0
    ds = _load(root)
    assert ds.num_episodes == 1 and len(ds) == 45 and ds.fps == 30  # Franka default: 30 fps
    assert sorted(ds.meta.video_keys) == ["observation.images.front", "observation.images.wrist"]
    assert ds.features["action"]["names"][-1] == "gripper" and ds[0]["action"].shape == (8,)
