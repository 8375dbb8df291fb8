"""The suite's skip policy (tests/conftest.py): under UTTG_NO_SKIP=1 a skip fails unless allow-listed."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

CASES = """
import pytest

def test_runs():
    pass

def test_missing_locked_dependency():
    pytest.importorskip("no_such_module_uttg")

def test_optional_viz_extra():
    pytest.skip("could not import 'rerun': No module named 'rerun'")

@pytest.mark.allowed_skip("documented reason")
def test_marked():
    pytest.skip("legitimately optional")

@pytest.mark.xfail(reason="known")
def test_expected_failure():
    assert False
"""

COLLECT_SKIP = """
import pytest
pytest.importorskip("no_such_module_uttg_either")

def test_never_collected():
    pass
"""


def _run(tmp_path: Path, no_skip: str | None, source: str = CASES) -> tuple[int, str]:
    """Run pytest on one generated test file with the suite's conftest, in a subprocess."""
    shutil.copy(Path(__file__).with_name("conftest.py"), tmp_path / "conftest.py")
    (tmp_path / "test_cases.py").write_text(source)
    (tmp_path / "pytest.ini").write_text("[pytest]\nmarkers =\n    allowed_skip(reason): ok\n    slow: slow\n")
    env = {k: v for k, v in os.environ.items() if k != "UTTG_NO_SKIP"}
    if no_skip is not None:
        env["UTTG_NO_SKIP"] = no_skip
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-rA", "-p", "no:cacheprovider", "-p", "no:randomly", str(tmp_path)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    return proc.returncode, proc.stdout


def test_without_the_variable_skips_stay_skips(tmp_path: Path) -> None:
    code, out = _run(tmp_path, None)
    assert code == 0, out
    assert "1 passed, 3 skipped, 1 xfailed" in out
    code, out = _run(tmp_path, None, COLLECT_SKIP)
    assert code == 5 and "1 skipped" in out, out  # nothing ran: pytest's "no tests" exit


def test_under_uttg_no_skip_a_module_level_importorskip_fails_collection(tmp_path: Path) -> None:
    code, out = _run(tmp_path, "1", COLLECT_SKIP)
    assert code == 2, out  # a collection error interrupts the whole run
    assert "ERROR test_cases.py" in out and "skipped under UTTG_NO_SKIP=1" in out


@pytest.mark.parametrize("value", ["1", "true"])
def test_under_uttg_no_skip_a_skip_fails_except_the_allow_list(tmp_path: Path, value: str) -> None:
    code, out = _run(tmp_path, value)
    assert code == 1, out
    assert "FAILED test_cases.py::test_missing_locked_dependency" in out
    assert "1 failed, 1 passed, 2 skipped, 1 xfailed" in out  # the allow-listed and the marked skip stay
    for allowed in ("test_optional_viz_extra", "test_marked"):
        assert f"FAILED test_cases.py::{allowed}" not in out
    assert "skipped under UTTG_NO_SKIP=1" in out
