"""The real page in a real browser: Debian's Chromium loads it over HTTPS (the generated certificate, pinned
by its key), the page's WebXR code runs on the test XR device (``xr_shim.js``), and the server sees the
handshake, the token, device stamps, and the page reconnecting after the server restarts."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest

from tests.sources.webxr_browser import browser, open_page
from tests.sources.webxr_helpers import HOME_TCP, open_source, wait_until

TOKEN = "browser-test-token-0123456789"
DOCS_IMAGE = Path(__file__).resolve().parents[2] / "docs" / "images" / "webxr_page.png"


def test_the_page_streams_device_stamped_poses_and_reconnects(tmp_path) -> None:
    source = open_source(token=TOKEN, tls=True, cert_dir=str(tmp_path))
    assert source.certificate is not None and source.url.startswith("https://127.0.0.1:")
    port = source.port
    try:
        with browser(source.certificate.spki_sha256) as context:
            bad, response = open_page(context, source.url.replace(TOKEN, "x" * len(TOKEN)))
            assert response.status == 403 and source.stats["refused_token"] == 1
            bad.close()
            page, response = open_page(context, source.url)
            assert response.status == 200
            page.click("#start-vr")
            assert wait_until(lambda: source.stats["accepted"] >= 150, 30.0), source.stats
            samples = source.poll(0.0)
            times = np.array(page.evaluate("window.__xrTest.times"))
            status = page.inner_text("#status")
            if os.environ.get("UTTG_UPDATE_DOCS"):
                DOCS_IMAGE.parent.mkdir(exist_ok=True)
                page.screenshot(path=str(DOCS_IMAGE))

            assert source.device == "controllers" and "clock offset" in status
            stamps = np.array([s.t for s in samples])
            arrivals = np.array([s.t_arrival for s in samples])
            assert np.all(np.diff(stamps) > 0) and np.all(stamps <= arrivals)
            # the stamps are the frames' times (their spacing), not the arrivals' (which jitter)
            tail = np.array([s.seq for s in samples[-60:]])
            device_gaps = np.diff(times[tail - 1]) / 1e3
            # a gap that spans an update of the clock estimate (a ping every 0.25 s) moves by the update: a few
            # of the 59 (a CI run under load: one gap off by more than 0.5 ms)
            assert np.mean(np.abs(np.diff(stamps[-60:]) - device_gaps) < 5e-4) >= 0.9
            latency_ms = 1e3 * (arrivals - stamps)
            print(f"page -> source latency over {len(samples)} samples: p50 {np.percentile(latency_ms, 50):.2f} ms, "
                  f"p99 {np.percentile(latency_ms, 99):.2f} ms; clock {source.describe()['clock']}")  # fmt: skip
            moved = np.ptp([s.poses[0][:3, 3] for s in samples], axis=0)  # the left arm followed the circle
            assert moved[1] > 0.05 and moved[2] > 0.05 and np.allclose(samples[-1].poses[1], HOME_TCP[1])
            assert samples[-1].gripper is not None and samples[-1].gripper[1] == 0.5  # right trigger half

            source.close()  # the server restarts on the same port; the page reconnects by itself
            time.sleep(0.5)
            source = open_source(token=TOKEN, tls=True, cert_dir=str(tmp_path), port=port)
            assert wait_until(lambda: source.stats["accepted"] >= 20, 20.0), source.stats
            assert "reconnects: 1" in page.inner_text("#status") or wait_until(
                lambda: "reconnects: 1" in page.inner_text("#status"), 5.0
            )
            again = source.poll(0.0)
            assert np.all(np.diff([s.t for s in again]) > 0)
    finally:
        source.close()


@pytest.mark.slow
def test_an_episode_recorded_from_the_browser_loads(tmp_path) -> None:
    """``uttg-record --source.type webxr`` in its own process, the page in Chromium: the episode is saved, the
    dataset loads, the left arm followed the controller, and the metadata holds the clock estimate."""
    import json
    import socket
    import subprocess
    import sys

    from tests.cli.recording import SMALL, load_dataset

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    (tmp_path / "token").write_text(TOKEN)
    root = tmp_path / "ds"
    args = ["--source.type", "webxr", "--source.port", str(port), "--source.tls", "true",
            "--source.cert_dir", str(tmp_path / "cert"), "--source.token_file", str(tmp_path / "token"),
            "--source.show_qr", "false", "--robot", "aloha", "--dataset.root", str(root),
            "--dataset.num_episodes", "1", "--dataset.episode_time_s", "4", "--dataset.fps", "10",
            "--sim.cameras", "[]", *SMALL]  # fmt: skip
    log = open(tmp_path / "record.log", "w+")
    proc = subprocess.Popen([sys.executable, "-m", "uttg_collect.cli.record", *args], stdout=log, stderr=log)
    try:
        assert wait_until(lambda: "webxr: open this URL" in (tmp_path / "record.log").read_text(), 120.0)
        url = f"https://127.0.0.1:{port}/?token={TOKEN}"
        assert url in (tmp_path / "record.log").read_text()
        from uttg_collect.sources.webxr.security import certificate

        with browser(certificate("127.0.0.1", tmp_path / "cert").spki_sha256) as context:
            page, response = open_page(context, url)
            assert response.status == 200
            page.click("#start-vr")
            assert proc.wait(timeout=180) == 0, (tmp_path / "record.log").read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
        log.close()
    ds = load_dataset(root)
    assert ds.num_episodes == 1 and len(ds) >= 30
    action = np.stack([ds[i]["action"].numpy() for i in range(len(ds))])
    assert np.ptp(action[:, :6], axis=0).max() > 0.02  # the left arm moved with the circling controller
    (meta_path,) = sorted((root / "meta" / "uttg" / "episodes").glob("episode_*.json"))
    meta = json.loads(meta_path.read_text())
    clock = meta["source"]["clock"]
    assert meta["source"]["type"] == "webxr" and clock["exchanges"] > 5 and clock["rtt_ms_min"] < 50
    inputs = np.load(meta_path.with_suffix(".npz"))
    delay_ms = 1e3 * (inputs["input_arrival"] - inputs["input_stamp"])
    print(f"recorded: {len(ds)} frames, clock {clock}; page -> pipeline delay p50 "
          f"{np.percentile(delay_ms, 50):.2f} ms, p99 {np.percentile(delay_ms, 99):.2f} ms")  # fmt: skip
