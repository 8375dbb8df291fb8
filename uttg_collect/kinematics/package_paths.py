"""Resolve ``package://NAME/...`` references without ROS.

URDFs from PyPI packages (example-robot-data's cmeel wheel, gym-aloha's assets) name their meshes and
sometimes themselves with ROS ``package://`` URIs. We find ``NAME`` among, in order: the directories in
``ROS_PACKAGE_PATH``, ``<site-packages>/cmeel.prefix/share`` (where cmeel wheels install ROS-style packages),
``<prefix>/share``, an importable Python package of that name, and the ancestors of the referring file.
"""

from __future__ import annotations

import hashlib
import importlib.util
import logging
import os
import re
import site
import sys
import sysconfig
import tempfile
from functools import lru_cache
from pathlib import Path

from uttg_collect.kinematics.errors import PackagePathError

log = logging.getLogger(__name__)

PACKAGE_URI = re.compile(r"package://([^/\"'<>\s]+)/([^\"'<>\s]*)")


def _share_roots() -> list[Path]:
    roots: list[Path] = []
    for entry in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
        if entry:
            roots.append(Path(entry))
    site_dirs = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    try:
        site_dirs.update(site.getsitepackages())
    except AttributeError:  # some embedded interpreters have no site.getsitepackages
        pass
    for sp in sorted(site_dirs):
        roots.append(Path(sp) / "cmeel.prefix" / "share")
    roots.append(Path(sys.prefix) / "share")
    return roots


@lru_cache(maxsize=64)
def _find_package_cached(name: str) -> Path | None:
    for root in _share_roots():
        if root.name == name and root.is_dir():
            return root
        candidate = root / name
        if candidate.is_dir():
            return candidate
    spec = importlib.util.find_spec(name.replace("-", "_")) if name.replace("-", "_").isidentifier() else None
    if spec is not None and spec.submodule_search_locations:
        return Path(next(iter(spec.submodule_search_locations)))
    return None


def find_package(name: str, referrer: Path | None = None) -> Path:
    """Directory of ROS-style package ``name``; ``referrer`` (a file inside it) is the last resort."""
    found = _find_package_cached(name)
    if found is not None:
        return found
    if referrer is not None:
        for parent in Path(referrer).resolve().parents:
            if parent.name == name:
                return parent
    raise PackagePathError(
        f"cannot resolve 'package://{name}/': no directory named '{name}' in ROS_PACKAGE_PATH, in "
        f"<site-packages>/cmeel.prefix/share or as a Python package; install the package that ships it "
        f"or add its parent directory to ROS_PACKAGE_PATH"
    )


def package_reference(path: Path) -> str | None:
    """``package://NAME/rest`` for a file inside an installed share root or site-packages, else None."""
    path = Path(path).resolve()
    site_dirs = {Path(sysconfig.get_paths()["purelib"]).resolve(), Path(sysconfig.get_paths()["platlib"]).resolve()}
    for root in [r.resolve() for r in _share_roots() if r.is_dir()] + sorted(site_dirs):
        try:
            rel = path.relative_to(root)
        except ValueError:
            continue
        if len(rel.parts) >= 2 and rel.parts[0] != "cmeel.prefix":
            return f"package://{rel.parts[0]}/{'/'.join(rel.parts[1:])}"
    return None


def resolve_uri(uri: str, base_dir: Path) -> Path:
    """A ``package://`` URI, an absolute path or a path relative to ``base_dir`` → an absolute path."""
    match = PACKAGE_URI.fullmatch(uri.strip())
    if match:
        return find_package(match.group(1), referrer=base_dir / "_") / match.group(2)
    if uri.startswith("file://"):
        uri = uri[len("file://") :]
    path = Path(uri).expanduser()
    return path if path.is_absolute() else (base_dir / path).resolve()


def resolve_package_uris(text: str, referrer: Path) -> tuple[str, int]:
    """Replace every resolvable ``package://`` URI in ``text`` by an absolute path.

    Returns the new text and the number of URIs left unresolved (logged once each, left as they were).
    """
    unresolved: set[str] = set()

    def substitute(match: re.Match[str]) -> str:
        try:
            return str(find_package(match.group(1), referrer=referrer) / match.group(2))
        except PackagePathError:
            unresolved.add(match.group(1))
            return match.group(0)

    new_text = PACKAGE_URI.sub(substitute, text)
    for name in sorted(unresolved):
        log.warning("%s: package://%s/ not found; mesh references to it are left unresolved", referrer, name)
    return new_text, len(unresolved)


def cache_dir() -> Path:
    """Where generated copies of URDFs go (``$XDG_CACHE_HOME/uttg_collect`` or the temp dir)."""
    base = os.environ.get("XDG_CACHE_HOME")
    root = Path(base) if base else Path.home() / ".cache"
    target = root / "uttg_collect" / "urdf"
    try:
        target.mkdir(parents=True, exist_ok=True)
        return target
    except OSError:
        fallback = Path(tempfile.gettempdir()) / "uttg_collect_urdf"
        fallback.mkdir(parents=True, exist_ok=True)
        return fallback


def urdf_with_resolved_packages(path: Path) -> Path:
    """``path`` itself if it has no ``package://`` URIs, else a cached copy with absolute mesh paths."""
    text = Path(path).read_text(encoding="utf-8")
    if "package://" not in text:
        return Path(path)
    new_text, _ = resolve_package_uris(text, referrer=Path(path))
    digest = hashlib.sha1(new_text.encode("utf-8")).hexdigest()[:12]
    out = cache_dir() / f"{Path(path).stem}-{digest}.urdf"
    if not out.exists():
        tmp = out.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(new_text, encoding="utf-8")
        tmp.replace(out)  # atomic: concurrent processes never see a half-written file
    return out
