"""The skips a CI run may have, and why; under CI (the variable CI=true) any other skip fails.

A missing tool must not turn tests into skips while CI stays green: the project's own files
(pyproject.toml, Makefile) install numba, pyarrow, libcosimpy, Ecos, and `make build` needs the C
compiler and writes build/, so a skip for any of them on CI means a broken installation. What the
project cannot install is listed here, each with the reason it may be absent.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass

import pytest


@dataclass(frozen=True)
class ExpectedSkip:
    """A skip whose reason matches `reason` (a regular expression, searched) is expected when
    `applies()` holds; `why` says why the project cannot rule it out."""

    reason: str
    why: str
    applies: Callable[[], bool] = lambda: True


EXPECTED = (
    ExpectedSkip(r"valgrind is not installed",
                 "valgrind is a system package (apt-get install valgrind); pip cannot install it"),
    ExpectedSkip(r"CPython 3\.1[1-3]\S* (is )?(not installed|absent|not found)",
                 "the other CPython versions (pyenv, python3.X) are the machine's, not the project's"),
    ExpectedSkip(r"no other CPython 3\.1[1-3] with a shared libpython on this machine",
                 "the other CPython versions (pyenv, python3.X) are the machine's, not the project's"),
    ExpectedSkip(r"no CPython older than 3\.\d+ on this machine",
                 "an unsupported (older) CPython is the machine's, not the project's"),
    ExpectedSkip(r"no libcosimpy wheel for CPython",
                 "libcosimpy publishes wheels for some CPython versions only"),
    ExpectedSkip(r"Ecos needs pip", "Ecos (ecospy, tbb) has wheels for Linux only",
                 lambda: not sys.platform.startswith("linux")),
)


def under_ci() -> bool:
    """CI=true (any true-ish spelling), as CI services and .ci/run set it."""
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def skip_reason(longrepr: object) -> str:
    """The reason of a skip report (pytest stores (file, line, reason))."""
    reason = str(longrepr[2]) if isinstance(longrepr, tuple) and len(longrepr) == 3 else str(longrepr)
    return reason.removeprefix("Skipped: ")


def unexpected(reason: str) -> bool:
    """True when no entry of EXPECTED allows a skip with this reason."""
    return not any(e.applies() and re.search(e.reason, reason) for e in EXPECTED)


def failure_text(reason: str) -> str:
    return (f"unexpected skip under CI: {reason}\n(tests/expected_skips.py lists the skips a CI run may "
            "have; install what is missing, or add an entry that says why it cannot be installed)")


# ------------------------------------------------------------------ the pytest hooks (tests/conftest.py)
@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> pytest.TestReport:
    """Under CI, a test's unexpected skip (in setup or call) is reported as a failure."""
    report = yield
    _fail_unexpected(report)
    return report


@pytest.hookimpl(wrapper=True)
def pytest_make_collect_report(collector: pytest.Collector) -> pytest.CollectReport:
    """Under CI, a module skipped at collection (importorskip, allow_module_level) for an unexpected
    reason is a collection error."""
    report = yield
    _fail_unexpected(report)
    return report


def _fail_unexpected(report: pytest.TestReport | pytest.CollectReport) -> None:
    if report.skipped and not hasattr(report, "wasxfail") and under_ci():
        reason = skip_reason(report.longrepr)
        if unexpected(reason):
            report.outcome = "failed"
            report.longrepr = failure_text(reason)
