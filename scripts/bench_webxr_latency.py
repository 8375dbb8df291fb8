"""Page-to-command latency of ``--source.type webxr`` in a live ``uttg-record`` run, with the page in Chromium.

The page (the test XR device of ``tests/sources/xr_shim.js``, the page's real WebXR code) holds the left
controller's clutch and moves it in steps: every ``--period-ms`` it sends ``--burst-ms`` of frames at a new
position 3 cm from the last, then nothing, so the robot comes to rest between steps and every command is
exactly the previous one until an input moves it. For each step:

- *page send*: the first frame's device stamp (``performance.now()``, stamped as the frame is sent), mapped to
  the pipeline clock by the server's clock estimate (``input_stamp`` of the episode log);
- *arrival*: when the source handed it to the pipeline (``input_arrival``);
- *command*: the first servo command after it that differs from the one before (``command_t`` plus its
  lateness ``command_late_s``: when the servo sent it).

Page-to-command = command - page send. It contains the planner's command lookahead (the wall-clock planner
computes each tick ``--generator.lookahead_ms`` ahead, so the first tick a new input can change is that far out) and the
tick grid; the generator's smoothing lag (how long the command takes to *reach* the target) is not in it.

    uv run python scripts/bench_webxr_latency.py --episode-s 30 [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TOKEN = "0123456789abcdef0123456789abcdef"
#: a still command differs from the previous one by exactly 0; a moving one by far more than this [rad]
MOVED_RAD = 1e-9


def step_script(period_ms: float, burst_ms: float) -> str:
    """The test device's frames: the left grip squeezed, at alternating heights, sent only in bursts."""
    return f"""
window.__xrTest.frame = (t) => {{
  const cycle = Math.floor(t / {period_ms}), phase = t - {period_ms} * cycle;
  if (phase > {burst_ms}) return {{ inputs: [] }};
  const y = 1.2 + 0.03 * (cycle % 2), squeeze = {{ value: 1, pressed: true }};
  return {{ inputs: [{{ handedness: "left", grip: {{ p: [0.2, y, -0.3], q: [0, 0, 0, 1] }},
                      buttons: [{{ value: 0, pressed: false }}, squeeze] }}] }};
}};
"""


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def record(work: Path, episode_s: float, period_ms: float, burst_ms: float, lookahead_ms: float | None) -> Path:
    """Run ``uttg-record`` with the page in Chromium; the episode's ``.npz`` log."""
    from tests.sources.webxr_browser import browser, open_page
    from uttg_collect.sources.webxr.security import certificate

    port = free_port()
    (work / "token").write_text(TOKEN)
    root = work / "ds"
    args = ["--source.type", "webxr", "--source.port", str(port), "--source.tls", "true",
            "--source.cert_dir", str(work / "cert"), "--source.token_file", str(work / "token"),
            "--source.show_qr", "false", "--robot", "aloha", "--dataset.root", str(root),
            "--dataset.repo_id", "local/webxr_latency", "--dataset.num_episodes", "1",
            "--dataset.episode_time_s", str(episode_s), "--dataset.fps", "10", "--sim.cameras", "[]",
            "--sim.width", "64", "--sim.height", "48", "--progress", "false"]  # fmt: skip
    if lookahead_ms is not None:
        args += ["--generator.lookahead_ms", str(lookahead_ms)]
    log_path = work / "record.log"
    with open(log_path, "w+") as log:
        proc = subprocess.Popen([sys.executable, "-m", "uttg_collect.cli.record", *args], stdout=log, stderr=log)
        try:
            deadline = time.monotonic() + 180.0
            while "webxr: open this URL" not in log_path.read_text():
                if proc.poll() is not None or time.monotonic() > deadline:
                    raise SystemExit(f"uttg-record did not start:\n{log_path.read_text()[-3000:]}")
                time.sleep(0.2)
            pin = certificate("127.0.0.1", work / "cert").spki_sha256
            with browser(pin) as context:
                page, response = open_page(
                    context, f"https://127.0.0.1:{port}/?token={TOKEN}", step_script(period_ms, burst_ms)
                )
                if response is None or response.status != 200:
                    raise SystemExit(f"the page did not load: {response}")
                page.click("#start-vr")
                if proc.wait(timeout=episode_s + 240.0) != 0:
                    raise SystemExit(f"uttg-record failed:\n{log_path.read_text()[-3000:]}")
        finally:
            if proc.poll() is None:
                proc.kill()
    (npz,) = sorted((root / "meta" / "uttg" / "episodes").glob("episode_*.npz"))
    return npz


def analyse(npz: Path, gap_s: float) -> dict:
    """Per step: page send, arrival and first moved command (see module docstring)."""
    log = np.load(npz)
    stamp, arrival = log["input_stamp"], log["input_arrival"]
    sent = log["command_t"] + log["command_late_s"].astype(float)
    q = log["command_q"][:, :6]  # the left arm, which the left controller drives
    moved = np.flatnonzero(np.abs(np.diff(q, axis=0)).max(axis=1) > MOVED_RAD) + 1
    still_before = np.concatenate([[0], np.diff(moved)]) > 5  # moves after >= 5 still ticks
    firsts = [i for i in range(1, len(stamp)) if stamp[i] - stamp[i - 1] > gap_s]  # first frame of each burst
    rows = []
    for i in firsts:
        starts = moved[still_before & (log["command_t"][moved] >= stamp[i])]
        if len(starts) == 0:
            continue
        n = int(starts[0])
        if sent[n] > arrival[i] + 0.2:
            continue  # the arm was still moving when this step came: its first command cannot be told
        rows.append((stamp[i], arrival[i], float(sent[n]), float(log["command_t"][n])))
    r = np.array(rows)
    total, transport, rest = 1e3 * (r[:, 2] - r[:, 0]), 1e3 * (r[:, 1] - r[:, 0]), 1e3 * (r[:, 2] - r[:, 1])

    def pct(x: np.ndarray) -> dict:
        return {"p50": round(float(np.percentile(x, 50)), 2), "p99": round(float(np.percentile(x, 99)), 2),
                "max": round(float(x.max()), 2)}  # fmt: skip

    return {
        "steps": len(firsts),
        "measured": len(rows),
        "page_to_command_ms": pct(total),
        "page_to_arrival_ms": pct(transport),
        "arrival_to_command_ms": pct(rest),
        "inputs": int(len(stamp)),
        "command_late_ms_p99": round(float(1e3 * np.percentile(log["command_late_s"], 99)), 3),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episode-s", type=float, default=30.0)
    parser.add_argument("--period-ms", type=float, default=1200.0, help="one step every this many ms")
    parser.add_argument("--burst-ms", type=float, default=200.0, help="frames sent after each step for this long")
    parser.add_argument("--lookahead-ms", type=float, default=None, help="--generator.lookahead_ms (default its own)")
    parser.add_argument("--npz", type=Path, default=None, help="analyse this episode log instead of recording")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--keep", type=Path, default=None, help="record into this directory and keep it")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="uttg-webxr-latency-") as tmp:
        work = args.keep or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        npz = args.npz or record(work, args.episode_s, args.period_ms, args.burst_ms, args.lookahead_ms)
        result = analyse(npz, gap_s=0.5 * (args.period_ms - args.burst_ms) / 1000.0)
        if args.npz is None:
            meta = json.loads(npz.with_suffix(".json").read_text())
            result["clock"] = meta["source"]["clock"]
            result["servo"] = {k: meta.get("servo", {}).get(k) for k in ("command_underruns", "guard_acted")}
    result["load"] = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    print(json.dumps(result, indent=1))
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
