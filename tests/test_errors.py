"""One root: every exception class uttg_collect defines derives from ``UttgError``, so a caller (a CLI, a
LeRobot script) can tell "uttg_collect refused, with a message" from a bug by catching one class."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import uttg_collect
from uttg_collect.errors import UttgError


def test_every_project_exception_derives_from_uttg_error() -> None:
    orphans = []
    for info in pkgutil.walk_packages(uttg_collect.__path__, "uttg_collect."):
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if (
                inspect.isclass(obj)
                and issubclass(obj, BaseException)
                and obj.__module__ == info.name
                and not issubclass(obj, UttgError)
            ):
                orphans.append(f"{info.name}.{name}")
    assert not orphans, f"exceptions outside UttgError: {orphans}"
