"""``scripts/bench_pareto.py`` end to end on a small recording: JSON, table in the docs file, one PNG per case."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from uttg_collect.kinematics.robot_config import load_robot

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "bench_pareto.py"


def test_bench_writes_table_curves_and_pngs(tmp_path):
    robot = load_robot("aloha")
    t = np.arange(0, 3.0, 1 / 50)
    q = robot.home_action + 0.1 * np.sin(2 * np.pi * 0.5 * t[:, None] + np.linspace(0, 2, robot.action_dim))
    data = tmp_path / "rec.npz"
    np.savez(data, timestamp=t, action=q, episode_index=np.zeros(len(t), int))
    readme = tmp_path / "bench.md"
    readme.write_text("before\n<!-- bench:pareto:start -->\nold\n<!-- bench:pareto:end -->\nafter\n")
    out = tmp_path / "out.json"
    methods = "linear,oneeuro:min_cutoff=1:beta=16,oneeuro:min_cutoff=1:beta=64"
    subprocess.run(
        [
            sys.executable,
            str(SCRIPT),
            "--input",
            str(data),
            "--cases",
            "clean@25,leader-usb@25+80ms",
            "--methods",
            methods,
            "--frontier-delays",
            "0,1",
            "--frontier-betas",
            "1e6",
            "--png-dir",
            str(tmp_path),
            "--json",
            str(out),
            "--readme",
            str(readme),
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    result = json.loads(out.read_text())
    assert set(result) == {"clean@25", "leader-usb@25+80ms"}
    delayed = result["leader-usb@25+80ms"]
    assert delayed["delay_ms"] == 81.0  # the preset's 1 ms read plus the case's 80 ms
    assert delayed["results"]["linear"]["latency_ms"] > 120
    curves = result["clean@25"]["curves"]
    assert len(curves["oneeuro min_cutoff 1, beta sweep"]) == 2 and curves["causal-LTI frontier"]
    text = readme.read_text()
    assert "old" not in text and text.startswith("before") and text.endswith("after\n")
    assert "| clean@25 | oneeuro:min_cutoff=1:beta=16 |" in text
    assert (tmp_path / "pareto_clean_25.png").stat().st_size > 10_000
    assert (tmp_path / "pareto_leader-usb_25_80ms.png").exists()
