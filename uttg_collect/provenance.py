"""Which software produced a recording: stored with every episode so a later re-run can tell whether the
generator it would use is the one that recorded (``uttg-replay --source input`` warns when not)."""

from __future__ import annotations

import functools
import importlib.metadata
import subprocess
from pathlib import Path
from typing import TypedDict

DISTRIBUTION = "lerobot_teleoperator_uttg"
TRACKED = ("lerobot", "mujoco", "placo", "numpy", "scipy", "filterpy")


def _version(name: str) -> str | None:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(
            ["git", *args], cwd=Path(__file__).resolve().parent, capture_output=True, text=True, timeout=5, check=True
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


class Software(TypedDict):
    """What :func:`software` returns (stored as an episode's ``software``)."""

    uttg_collect: str | None  # the distribution's version
    git_commit: str | None
    git_dirty: bool | None
    packages: dict[str, str | None]  # version of each of TRACKED, None when not installed


@functools.cache
def software() -> Software:
    """``{"uttg_collect": version, "git_commit": sha or None, "git_dirty": bool or None, "packages": {...}}``.

    The commit is read only when the package runs from a git checkout of itself (a wheel install has none).
    """
    top = _git("rev-parse", "--show-toplevel")
    inside = top is not None and (Path(top) / "uttg_collect").resolve() == Path(__file__).resolve().parent
    commit = _git("rev-parse", "HEAD") if inside else None
    dirty = None
    if commit is not None:
        status = _git("status", "--porcelain", "--untracked-files=no", "--", "uttg_collect")
        dirty = None if status is None else bool(status)
    return {
        "uttg_collect": _version(DISTRIBUTION),
        "git_commit": commit,
        "git_dirty": dirty,
        "packages": {name: _version(name) for name in TRACKED},
    }


def generator_changed(recorded: dict | None) -> str | None:
    """Why the generator code may differ from the one recorded in ``recorded`` (a :func:`software` dict)."""
    if not recorded:
        return "the episode does not say which uttg_collect recorded it (written before provenance was stored)"
    now = software()
    if recorded.get("uttg_collect") != now["uttg_collect"]:
        return f"recorded with uttg_collect {recorded.get('uttg_collect')}, this is {now['uttg_collect']}"
    old, new = recorded.get("git_commit"), now["git_commit"]
    if old and new and old != new:
        return f"recorded at commit {old[:10]}, this checkout is {new[:10]}"
    if recorded.get("git_dirty") or now["git_dirty"]:
        return "recorded or running with uncommitted changes to uttg_collect"
    return None
