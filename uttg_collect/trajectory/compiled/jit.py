"""``kernel``: numba's ``njit`` with an on-disk cache that is never stale and works wherever the package is.

numba checks a cached kernel against its own source file only, not the files of the kernels it calls; after an
edit or an upgrade that changed a callee, it would load the old machine code. So the cache lives in a directory
named after a hash of every source file here (``kernels-<hash>``): changed sources, new directory. The first
writable of ``NUMBA_CACHE_DIR`` (if set), ``__pycache__`` beside these files, the user's cache directory and
the system's temporary directory holds it; if none is writable the kernels compile in memory in every process
(with a warning). ``error_model="numpy"``: a division by zero gives inf/NaN as in numpy (the planner's limit
arithmetic relies on ``1/inf = 0``), never an exception.
"""

from __future__ import annotations

import contextlib
import getpass
import hashlib
import os
import tempfile
import warnings
from collections.abc import Callable, Iterator
from functools import cache
from pathlib import Path
from typing import Any, TypeVar

import numba
from numba.core import config as _numba_config

F = TypeVar("F", bound=Callable[..., Any])

numba_config: Any = _numba_config  # its settings are set at import time, untyped
_OPTIONS: dict[str, Any] = {"nogil": True, "error_model": "numpy", "boundscheck": False}
_HERE = Path(__file__).resolve().parent


def source_key() -> str:
    """Hash of the kernels' sources (names and contents of every module in this package)."""
    digest = hashlib.sha256()
    for path in sorted(_HERE.glob("*.py")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _user() -> str:
    try:
        return getpass.getuser()
    except (KeyError, OSError):  # no passwd entry (containers with an arbitrary uid)
        return str(os.getuid())


def candidate_roots() -> list[Path]:
    """Where the cache may live, in order of preference."""
    roots = [Path(os.environ["NUMBA_CACHE_DIR"])] if os.environ.get("NUMBA_CACHE_DIR") else []
    xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    roots += [_HERE / "__pycache__", Path(xdg) / "uttg_collect", Path(tempfile.gettempdir()) / f"uttg-{_user()}"]
    return roots


def _writable(directory: Path) -> bool:
    try:
        directory.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=directory).close()
    except OSError:
        return False
    return True


@cache
def cache_dir() -> Path | None:
    """The kernels' cache directory (created), or None when no location is writable."""
    key = f"kernels-{source_key()}"
    for root in candidate_roots():
        if _writable(root / key):
            return root / key
    warnings.warn(
        "no writable location for the planner's compiled kernels (tried "
        + ", ".join(str(r) for r in candidate_roots())
        + "); they compile again in every process. Set NUMBA_CACHE_DIR to a writable directory.",
        RuntimeWarning,
        stacklevel=3,
    )
    return None


@contextlib.contextmanager
def _numba_cache_dir(directory: Path) -> Iterator[None]:
    """numba fixes a function's cache path when it is decorated: point it at ``directory`` just for that."""
    previous = numba_config.CACHE_DIR
    numba_config.CACHE_DIR = str(directory)
    try:
        yield
    finally:
        numba_config.CACHE_DIR = previous


def kernel(function: F) -> F:
    """Compile ``function`` lazily (first call) in nopython mode, cached in :func:`cache_dir`."""
    directory = cache_dir()
    if directory is None:
        return numba.njit(cache=False, **_OPTIONS)(function)  # type: ignore[no-any-return]
    with _numba_cache_dir(directory):
        return numba.njit(cache=True, **_OPTIONS)(function)  # type: ignore[no-any-return]
