"""pytest plugin: no silent skips in CI.

A test that needs gcc, a shared libpython, ecos, libcosim, unshare or another
Python skips with its reason on a machine that lacks it.  In CI (``.ci/run``
runs with CI=true) such a machine must not turn the check green: every skip,
of a test or of a whole module (``importorskip``), is reported as a failure
that carries the skip's reason.  Expected failures (xfail) are not skips.
Loaded by ``tests/conftest.py``.
"""

from __future__ import annotations

import os

import pytest


def _in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def _skip_reason(longrepr) -> str:
    if isinstance(longrepr, tuple) and len(longrepr) == 3:  # (path, line, "Skipped: why")
        return f"{longrepr[2]} ({longrepr[0]}:{longrepr[1]})"
    return str(longrepr)


def _fail_skip(report) -> None:
    report.outcome = "failed"
    report.longrepr = (
        f"skipped under CI=true, which allows no skip: {_skip_reason(report.longrepr)}"
    )


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if _in_ci() and report.skipped and not hasattr(report, "wasxfail"):
        _fail_skip(report)


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    report = outcome.get_result()
    if _in_ci() and report.skipped:  # a module-level importorskip or skip
        _fail_skip(report)
