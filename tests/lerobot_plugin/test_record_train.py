"""End to end with the stock LeRobot CLIs (subprocesses, as a user runs them): record -> train -> replay.

Records two short episodes of the scripted operator on ``uttg_sim_aloha`` with ``lerobot-record``, trains ACT
on them for a few CPU steps with ``lerobot-train`` (no pretrained backbone download), and replays episode 1
with ``lerobot-replay`` (connect() resets to that episode's scene). Proves the dataset is usable as recorded.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

CAMERAS = "--robot.cameras={top: {type: uttg_mujoco, width: 128, height: 96}}"


def _cli(name: str, args: list[str], env: dict[str, str], cwd: Path, timeout: float = 180) -> str:
    executable = Path(sys.executable).parent / name  # the console script installed with lerobot
    result = subprocess.run(
        [str(executable), *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=timeout,
        stdin=subprocess.DEVNULL,
    )
    if result.returncode != 0:
        raise AssertionError(f"{name} failed with rc {result.returncode}:\n{result.stderr[-4000:]}")
    return result.stdout + result.stderr


def dataset_args(repo_id: str, root: Path, episodes: int, seconds: float) -> list[str]:
    """lerobot-record's (and lerobot-rollout's) dataset flags: local, no reset phase, no sounds."""
    return [
        f"--dataset.repo_id={repo_id}",
        f"--dataset.root={root}",
        f"--dataset.num_episodes={episodes}",
        f"--dataset.episode_time_s={seconds:g}",
        "--dataset.reset_time_s=0",
        "--dataset.single_task=transfer the cube",
        "--dataset.push_to_hub=false",
        "--play_sounds=false",
    ]


def act_train_args(repo_id: str, root: Path, out: Path) -> list[str]:
    """lerobot-train: ACT for 3 CPU steps, no pretrained backbone (nothing to download)."""
    return [
        f"--dataset.repo_id={repo_id}",
        f"--dataset.root={root}",
        "--dataset.video_backend=pyav",
        "--policy.type=act",
        "--policy.device=cpu",
        "--policy.pretrained_backbone_weights=null",
        "--policy.push_to_hub=false",
        "--policy.chunk_size=10",
        "--policy.n_action_steps=10",
        "--steps=3",
        "--batch_size=2",
        "--num_workers=0",
        "--log_freq=1",
        f"--output_dir={out}",
        "--wandb.enable=false",
    ]


@pytest.fixture
def cli_env(tmp_path) -> dict[str, str]:
    env = dict(os.environ)
    env.update(
        HF_HUB_OFFLINE="1",
        HF_LEROBOT_HOME=str(tmp_path / "hf_lerobot"),
        HF_LEROBOT_CALIBRATION=str(tmp_path / "calibration"),
        WANDB_MODE="disabled",
    )
    env.setdefault("MUJOCO_GL", "egl")
    return env


def test_record_train_replay_with_the_stock_clis(tmp_path, cli_env):
    root = tmp_path / "demo"
    log = _cli(
        "lerobot-record",
        [
            "--robot.type=uttg_sim_aloha",
            CAMERAS,
            "--teleop.type=uttg",
            "--teleop.source.type=scripted",
            *dataset_args("local/demo", root, 2, 2),
        ],
        cli_env,
        tmp_path,
    )
    assert "episode 1 starts from scene" in log  # each episode from its own scene (seed + index)
    info = json.loads((root / "meta" / "info.json").read_text())
    assert info["robot_type"] == "uttg_sim_aloha" and info["total_episodes"] == 2 and info["fps"] == 30
    assert info["features"]["action"]["names"][0] == "left_waist" and info["features"]["action"]["shape"] == [14]
    assert info["features"]["observation.images.top"]["shape"] == [96, 128, 3]

    out = tmp_path / "train"
    _cli("lerobot-train", act_train_args("local/demo", root, out), cli_env, tmp_path)
    assert (out / "checkpoints" / "000003" / "pretrained_model" / "model.safetensors").is_file()

    log = _cli(
        "lerobot-replay",
        [
            "--robot.type=uttg_sim_aloha",
            CAMERAS,
            "--robot.episode=1",
            "--dataset.repo_id=local/demo",
            f"--dataset.root={root}",
            "--dataset.episode=1",
            "--play_sounds=false",
        ],
        cli_env,
        tmp_path,
    )
    assert "episode 1 starts from scene" in log
