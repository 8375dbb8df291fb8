"""Suite-wide policy: under ``UTTG_NO_SKIP=1`` (set by ``.ci/run``) a skipped test fails, and slow tests
get a longer timeout than the default one in ``pyproject.toml``.

Why: every dependency the tests use is in ``uv.lock``, so on CI a skip can only mean a broken install or
a test that silently stopped checking anything. Skips that are legitimate by design are listed here
(``ALLOWED_SKIPS``) or marked on the test with ``@pytest.mark.allowed_skip("why")``.
"""

from __future__ import annotations

import os
from collections.abc import Generator

import pytest

NO_SKIP_ENV = "UTTG_NO_SKIP"

#: reason fragments of skips that stay skips under UTTG_NO_SKIP, with why they are optional
ALLOWED_SKIPS: dict[str, str] = {
    "'rerun'": "rerun-sdk is the optional [viz] extra, not part of `uv sync --frozen`",
}

#: per-test timeout of slow tests without their own @pytest.mark.timeout (the default is in pyproject)
SLOW_TIMEOUT_S = 1800


def _enforced() -> bool:
    return os.environ.get(NO_SKIP_ENV, "").strip() not in ("", "0", "false", "no")


def _skip_reason(longrepr: object) -> str:
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        return str(longrepr[2])
    return str(longrepr)


def _allowed(reason: str, item: pytest.Item | None = None) -> bool:
    if item is not None and item.get_closest_marker("allowed_skip") is not None:
        return True
    return any(fragment in reason for fragment in ALLOWED_SKIPS)


def _as_failure(reason: str) -> str:
    return (
        f"skipped under {NO_SKIP_ENV}=1, where every locked dependency must be importable and every "
        f"test must run: {reason}\n(allow a skip that is legitimate by design in tests/conftest.py "
        "ALLOWED_SKIPS or with @pytest.mark.allowed_skip)"
    )


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(
    item: pytest.Item, call: pytest.CallInfo
) -> Generator[None, pytest.TestReport, pytest.TestReport]:
    report = yield
    if report.skipped and not hasattr(report, "wasxfail") and _enforced():
        reason = _skip_reason(report.longrepr)
        if not _allowed(reason, item):
            report.outcome = "failed"
            report.longrepr = _as_failure(reason)
    return report


@pytest.hookimpl(wrapper=True)
def pytest_make_collect_report(
    collector: pytest.Collector,
) -> Generator[None, pytest.CollectReport, pytest.CollectReport]:
    """A module-level ``importorskip`` skips at collection: the same rule."""
    report = yield
    if report.skipped and _enforced():
        reason = _skip_reason(report.longrepr)
        if not _allowed(reason):
            report.outcome = "failed"
            report.longrepr = _as_failure(reason)
    return report


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if item.get_closest_marker("slow") is not None and item.get_closest_marker("timeout") is None:
            item.add_marker(pytest.mark.timeout(SLOW_TIMEOUT_S))
