"""Provenance stored with each episode, and the change detection uttg-replay --source input relies on."""

from __future__ import annotations

import subprocess
from pathlib import Path

from uttg_collect import provenance


def test_software_names_this_package_and_checkout() -> None:
    provenance.software.cache_clear()  # read now: a commit made since an earlier call would not count
    info = provenance.software()
    assert info["uttg_collect"] is not None
    assert set(info["packages"]) == set(provenance.TRACKED) and info["packages"]["lerobot"] == "0.6.1"
    project = Path(provenance.__file__).resolve().parents[1]
    head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=project)
    if head.returncode == 0:  # running from the project's checkout (CI, developers)
        assert info["git_commit"] == head.stdout.strip()


def test_generator_changed_explains_the_difference() -> None:
    now = provenance.software()
    clean = {**now, "git_dirty": False}
    assert provenance.generator_changed(None) is not None and "before provenance" in provenance.generator_changed({})
    assert "0.0.1" in provenance.generator_changed({**clean, "uttg_collect": "0.0.1"})
    if now["git_commit"]:
        assert "commit 0000000000" in provenance.generator_changed({**clean, "git_commit": "0" * 40})
    if not now["git_dirty"]:
        assert provenance.generator_changed(clean) is None
        assert "uncommitted" in provenance.generator_changed({**clean, "git_dirty": True})
