"""Imports point down: nothing outside ``uttg_collect/cli`` imports from ``uttg_collect.cli``."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "uttg_collect"


def _imported_modules(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
    return names


def test_no_module_outside_cli_imports_from_cli():
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.relative_to(PACKAGE).parts[0] == "cli":
            continue
        bad = sorted(m for m in _imported_modules(path) if m == "uttg_collect.cli" or m.startswith("uttg_collect.cli."))
        offenders += [f"{path.relative_to(PACKAGE.parent)}: {m}" for m in bad]
    assert not offenders, "modules outside cli/ import from it:\n" + "\n".join(offenders)
