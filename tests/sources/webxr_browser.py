"""Debian's Chromium driven by Playwright, with the test XR device (``xr_shim.js``) injected before the page.

A missing browser is a failure with the reason, never a skip: ``.ci/run`` installs it
(``apt-get install chromium``); ``UTTG_CHROMIUM`` points elsewhere.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest

SHIM = (Path(__file__).with_name("xr_shim.js")).read_text()
#: controllers at 72 Hz, both squeezed (clutch held): the left one circles 4 cm, the right trigger half pressed
BIMANUAL = """
window.__xrTest.frame = (t) => {
  const a = t / 400, press = { value: 0.5, pressed: true }, squeeze = { value: 1, pressed: true };
  return { inputs: [
    { handedness: "left", grip: { p: [0.2 + 0.04 * Math.cos(a), 1.2 + 0.04 * Math.sin(a), -0.3], q: [0, 0, 0, 1] },
      buttons: [{ value: 0, pressed: false }, squeeze] },
    { handedness: "right", grip: { p: [-0.2, 1.2, -0.3], q: [0, 0, 0, 1] }, buttons: [press, squeeze] } ] };
};
"""


def chromium_path() -> str:
    path = os.environ.get("UTTG_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
    if not Path(path).exists():
        pytest.fail(
            f"the WebXR browser test needs Chromium ({path} not found): apt-get install -y chromium, "
            "or set UTTG_CHROMIUM to a Chromium binary"
        )
    return path


@contextlib.contextmanager
def browser(spki_pin: str | None = None) -> Iterator:
    """A headless Chromium (Playwright ``Browser``); ``spki_pin`` trusts exactly that certificate key."""
    from playwright.sync_api import sync_playwright

    args = [
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",  # WebGL for the XR layer, in software
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
    ]
    if spki_pin:
        args.append(f"--ignore-certificate-errors-spki-list={spki_pin}")
    with tempfile.TemporaryDirectory(prefix="uttg-chromium-") as profile, sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            profile, executable_path=chromium_path(), headless=True, args=args, viewport={"width": 480, "height": 640}
        )
        try:
            yield context
        finally:
            context.close()


def open_page(context, url: str, script: str = BIMANUAL):
    page = context.new_page()
    page.add_init_script(SHIM + script)
    response = page.goto(url)
    return page, response
