"""Every CLI turns bad input into ONE line on stderr, exit code 2, no traceback, and writes nothing.

Each row runs the installed console script in a subprocess (what a user types), with the output paths under
``tmp_path``; afterwards neither the dataset root nor any ``--json``/``--dump``/``--plot``/``--out`` exists.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

BIN = Path(sys.executable).parent
ENV = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}


def _run(script: str, args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / script), *args], cwd=cwd, env=ENV, capture_output=True, text=True, timeout=120)


def _assert_one_line_refusal(proc: subprocess.CompletedProcess, *needles: str) -> None:
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr and "allow_pickle" not in proc.stderr
    assert len(lines) == 1, proc.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("inputs")
    out = {
        "malformed": d / "malformed.yaml",
        "unknown": d / "unknown.yaml",
        "list": d / "list.yaml",
        "badvalue": d / "badvalue.yaml",
        "garbage": d / "garbage.npz",
        "npy": d / "array.npz",
        "joints": d / "joints.npz",
    }
    out["malformed"].write_text("robot: aloha\ndataset:\n  fps: [1, 2\n")
    out["unknown"].write_text("robot: aloha\ndataset:\n  fpz: 3\n")
    out["list"].write_text("- robot\n- aloha\n")
    out["badvalue"].write_text("dataset:\n  fps: abc\n")
    out["garbage"].write_bytes(np.random.default_rng(0).bytes(300))
    with open(out["npy"], "wb") as f:
        np.save(f, np.zeros(3))
    from uttg_collect.kinematics.robot_config import load_robot

    robot = load_robot("aloha")
    t = np.arange(0, 3.0, 1 / 50)
    q = robot.home_action + 0.1 * np.sin(t[:, None] + np.arange(robot.action_dim))
    np.savez(out["joints"], timestamp=t, action=q.astype(np.float32), episode_index=np.zeros(len(t), int))
    return out


RECORD_CASES = {
    "fps zero": (["--dataset.fps=0"], ["--dataset.fps", "> 0"]),
    "fps negative": (["--dataset.fps", "-5"], ["--dataset.fps"]),
    "episode time zero": (["--dataset.episode_time_s=0"], ["--dataset.episode_time_s", "> 0"]),
    "width zero": (["--sim.width=0"], ["--sim.width", "> 0"]),
    "output rate nan": (["--generator.rate_out", ".nan"], ["generator.rate_out"]),
    "num episodes zero": (["--dataset.num_episodes", "0"], ["--dataset.num_episodes"]),
    "fps not a number": (["--dataset.fps=abc"], ["--dataset.fps", "abc"]),
    "unknown flag": (["--dataset.fpz", "3"], ["--dataset.fpz"]),
    "unknown source type": (["--source.type", "bogus"], ["--source.type", "scripted"]),
    "option of another source": (["--source.host", "::"], ["--source.host", "pose_stream"]),
    "missing config file": (["--config_path", "{tmp}/nope.yaml"], ["--config_path", "no such file"]),
    "malformed yaml": (["--config", "{malformed}"], ["--config", "YAML", "line"]),
    "unknown yaml key": (["--config", "{unknown}"], ["dataset.fpz", "YAML key"]),
    "top-level list": (["--config", "{list}"], ["--config", "mapping"]),
    "bad yaml value": (["--config", "{badvalue}"], ["dataset.fps", "abc"]),
    "unknown robot": (["--robot", "ur5"], ["--robot", "aloha", "franka"]),
    "garbage npz": (["--source.type", "replay", "--source.path", "{garbage}"], ["--source.path", ".npz"]),
    "npy not npz": (["--source.type", "replay", "--source.path", "{npy}"], ["--source.path", ".npz"]),
    "bad mode": (["--generator.mode", "turbo"], ["generator.mode"]),
    "bad clock": (["--clock", "fast"], ["--clock"]),
    "bad log level": (["--log_level", "LOUD"], ["--log_level"]),
    "bad port": (["--source.type", "pose_stream", "--source.port", "0"], ["--source.port"]),
    "bad method parameter": (["--generator.method", "uttg-rapid:mu=7"], ["mu"]),
    "two keys for one field": (
        ["--generator.method", "uttg-rapid:grid_ms=30:grid_periods=1"],
        ["generator.method", "grid_ms", "grid_periods"],
    ),
    "unknown method key": (["--generator.method", "uttg-rapid:horizon=3"], ["horizon_ms", "accepts"]),
}


@pytest.mark.parametrize("case", sorted(RECORD_CASES))
def test_record_refuses_bad_input(case, files, tmp_path) -> None:
    args, needles = RECORD_CASES[case]
    subst = {**{k: str(v) for k, v in files.items()}, "tmp": str(tmp_path)}
    args = [a.format(**subst) for a in args]
    root = tmp_path / "dataset"
    proc = _run("uttg-record", [*args, "--dataset.root", str(root), "--progress", "false"], tmp_path)
    _assert_one_line_refusal(proc, *needles)
    assert not root.exists()
    assert not (tmp_path / "outputs").exists()


def test_record_keeps_string_values_as_given(tmp_path) -> None:
    from uttg_collect.cli.record import parse_config

    cfg = parse_config(
        ["--source.type", "pose_stream", "--source.host", "::", "--dataset.repo_id", "yes", "--dataset.vpreset", "null"]
    )
    assert cfg.source.host == "::" and cfg.dataset.repo_id == "yes" and cfg.dataset.vpreset is None
    cfg = parse_config(["--source.type=pose_stream", "--source.host=0.0.0.0"])
    assert cfg.source.host == "0.0.0.0"


STREAM_CASES = {
    "rate-in zero": (["--rate-in", "0"], ["--rate-in"]),
    "rate-in negative": (["--rate-in", "-5"], ["--rate-in"]),
    "rate-in nan": (["--rate-in", "nan"], ["--rate-in"]),
    "rate-out zero": (["--rate-out", "0"], ["--rate-out"]),
    "rate-out below rate-in": (["--rate-in", "25", "--rate-out", "10"], ["--rate-out", "--rate-in"]),
    "rate-in above the file": (["--rate-in", "100", "--rate-out", "200"], ["--rate-in", "50"]),
    "method parameter": (["--methods", "uttg-rapid:mu=7"], ["mu"]),
    "unknown method": (["--methods", "warp-drive"], ["warp-drive"]),
    "negative delay": (["--delay-ms", "-3"], ["--delay-ms"]),
    "unknown robot": (["--robot", "ur5"], ["ur5"]),
    "garbage npz": (["--input", "{garbage}"], ["--input", ".npz"]),
    "missing input": (["--input", "{tmp}/nope.npz"], ["nope.npz"]),
    "bad episodes": (["--episodes", "a,b"], ["--episodes"]),
}


@pytest.mark.parametrize("case", sorted(STREAM_CASES))
def test_evaluate_stream_refuses_bad_input(case, files, tmp_path) -> None:
    args, needles = STREAM_CASES[case]
    subst = {**{k: str(v) for k, v in files.items()}, "tmp": str(tmp_path)}
    args = [a.format(**subst) for a in args]
    if "--input" not in args:
        args = ["--input", str(files["joints"]), *args]
    outputs = [tmp_path / "out.json", tmp_path / "dump.npz", tmp_path / "plot.png"]
    proc = _run(
        "uttg-evaluate",
        ["stream", *args, "--json", str(outputs[0]), "--dump", str(outputs[1]), "--plot", str(outputs[2])],
        tmp_path,
    )
    _assert_one_line_refusal(proc, *needles)
    assert not any(p.exists() for p in outputs)


OTHER_CASES = {
    "success rate-in nan": (
        "uttg-evaluate",
        ["success", "--input", "{joints}", "--task", "aloha_transfer_cube", "--rate-in", "nan"],
        ["--rate-in"],
    ),
    "success rate-out zero": (
        "uttg-evaluate",
        ["success", "--input", "{joints}", "--task", "aloha_transfer_cube", "--rate-out", "0"],
        ["--rate-out"],
    ),
    "success rate-out below rate-in": (
        "uttg-evaluate",
        ["success", "--input", "{joints}", "--task", "aloha_transfer_cube", "--rate-in", "50", "--rate-out", "20"],
        ["--rate-out"],
    ),
    "success garbage npz": (
        "uttg-evaluate",
        ["success", "--input", "{garbage}", "--task", "aloha_transfer_cube"],
        ["--input", ".npz"],
    ),
    "success unknown method": (
        "uttg-evaluate",
        ["success", "--input", "{joints}", "--task", "aloha_transfer_cube", "--methods", "warp"],
        ["warp"],
    ),
    "evaluate no subcommand": ("uttg-evaluate", [], ["uttg-evaluate"]),
    "evaluate unknown flag": ("uttg-evaluate", ["stream", "--input", "{joints}", "--bogus"], ["--bogus"]),
    "dataset not a dataset": ("uttg-evaluate", ["dataset", "--root", "{tmp}/none", "--out", "{tmp}/report"], ["none"]),
    "dataset z threshold": (
        "uttg-evaluate",
        ["dataset", "--root", "{tmp}/none", "--out", "{tmp}/report", "--z-threshold", "0"],
        ["--z-threshold"],
    ),
    "replay not a dataset": ("uttg-replay", ["--root", "{tmp}/none", "--json", "{tmp}/report.json"], ["none"]),
    "replay rate zero": ("uttg-replay", ["--root", "{tmp}/none", "--source", "input", "--rate-in", "0"], ["--rate-in"]),
    "replay episode not a number": ("uttg-replay", ["--root", "{tmp}/none", "--episode", "x"], ["--episode"]),
    "config unknown robot": ("uttg-config", ["show", "--robot", "ur5_nope"], ["ur5_nope"]),
    "config missing urdf": (
        "uttg-config",
        ["generate", "--urdf", "{tmp}/nope.urdf", "--out", "{tmp}/report/r.yaml"],
        ["nope.urdf"],
    ),
    "config no subcommand": ("uttg-config", [], ["uttg-config"]),
}


@pytest.mark.parametrize("case", sorted(OTHER_CASES))
def test_other_clis_refuse_bad_input(case, files, tmp_path) -> None:
    script, args, needles = OTHER_CASES[case]
    subst = {**{k: str(v) for k, v in files.items()}, "tmp": str(tmp_path)}
    args = [a.format(**subst) for a in args]
    proc = _run(script, args, tmp_path)
    _assert_one_line_refusal(proc, *needles)
    assert not (tmp_path / "report").exists() and not (tmp_path / "report.json").exists()
