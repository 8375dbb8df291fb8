"""The compiled kernels' on-disk cache: never stale, and usable when the package directory is read-only."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from uttg_collect.trajectory.compiled import jit

PACKAGE = Path(__file__).resolve().parents[2] / "uttg_collect"

PLAN = """
import numpy as np
from uttg_collect.trajectory.compiled import jit
from uttg_collect.trajectory.compiled.plan import build_plan
from uttg_collect.trajectory.limits import JointLimits
from uttg_collect.trajectory.plan_builder import PlanRequest, build_plan as plan
lim = JointLimits(np.full(2, -1.0), np.full(2, 1.0), np.ones(2), np.full(2, 4.0), np.full(2, 40.0))
z = np.zeros(2)
built = plan(PlanRequest(0.0, z, z, z, np.array([0.1, 0.2]), np.full((2, 2), 0.3), np.ones(2)), lim, 0.5, 0.1)
assert built.feasible and built.in_range
print(jit.cache_dir(), sum(build_plan.stats.cache_hits.values()), sum(build_plan.stats.cache_misses.values()))
"""


def test_the_cache_directory_is_named_after_the_sources() -> None:
    directory = jit.cache_dir()
    assert directory is not None and directory.name == f"kernels-{jit.source_key()}"
    assert directory.is_dir()


@pytest.mark.slow
def test_an_unwritable_package_and_home_fall_back_to_the_temporary_directory(tmp_path: Path) -> None:
    """A copy of the package whose ``__pycache__`` cannot be created (a file is in its place, as a read-only
    install would refuse it), a home cache that cannot exist: the kernels cache under TMPDIR, and a second
    process loads them from there instead of compiling again."""
    root = tmp_path / "site"
    shutil.copytree(PACKAGE, root / "uttg_collect", ignore=shutil.ignore_patterns("__pycache__"))
    (root / "uttg_collect" / "trajectory" / "compiled" / "__pycache__").write_text("not a directory")
    temp = tmp_path / "tmp"
    temp.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env |= {"PYTHONPATH": str(root), "XDG_CACHE_HOME": "/dev/null/cache", "TMPDIR": str(temp)}
    env["PYTHONDONTWRITEBYTECODE"] = "1"

    def run() -> list[str]:
        out = subprocess.run([sys.executable, "-c", PLAN], env=env, cwd=tmp_path, capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        return out.stdout.split()

    first, second = run(), run()
    assert Path(first[0]).parent.parent == temp and first[0] == second[0]
    assert first[2] != "0"  # compiled (a cache miss) the first time
    assert second[1] != "0" and second[2] == "0"  # loaded from the cache the second time
