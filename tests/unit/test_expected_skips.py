"""Under CI an unexpected skip fails the run; an expected one (tests/expected_skips.py) stays a skip."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from expected_skips import EXPECTED, unexpected

TESTS = Path(__file__).resolve().parents[1]

SAMPLE = '''
import pytest

def test_runs():
    assert True

def test_needs_numba():
    pytest.skip("numba missing or disabled")

def test_needs_valgrind():
    pytest.skip("valgrind is not installed (apt-get install valgrind)")

@pytest.mark.skipif(True, reason="needs build/ssp/step_rate.ssp (make build)")
def test_needs_build():
    pass

@pytest.mark.xfail(reason="known", strict=False)
def test_known_failure():
    assert False
'''
MODULE_SKIP = 'import pytest\npytest.importorskip("no_such_module_anywhere")\n\ndef test_x():\n    pass\n'


def _run(tmp_path: Path, ci: str | None, source: str = SAMPLE) -> subprocess.CompletedProcess:
    (tmp_path / "pytest.ini").write_text("[pytest]\n")
    (tmp_path / "test_sample.py").write_text(source)
    env = {k: v for k, v in os.environ.items() if k not in ("CI", "PYTEST_ADDOPTS")}
    env["PYTHONPATH"] = str(TESTS)
    if ci is not None:
        env["CI"] = ci
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "expected_skips", "-p", "no:cacheprovider",
                           "-p", "no:xdist", "-q", "-rA", str(tmp_path)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)


def test_outside_ci_skips_stay_skips(tmp_path):
    result = _run(tmp_path, ci=None)
    assert result.returncode == 0, result.stdout
    assert "1 passed, 3 skipped, 1 xfailed" in result.stdout


def test_under_ci_only_the_expected_skips_remain(tmp_path):
    result = _run(tmp_path, ci="true")
    out = result.stdout
    assert result.returncode == 1, out
    assert "FAILED test_sample.py::test_needs_numba" in out  # skipped in the test
    assert "ERROR test_sample.py::test_needs_build" in out  # skipped by a mark (setup)
    assert "SKIPPED" in out and "valgrind is not installed" in out  # the expected one
    assert "1 xfailed" in out and "unexpected skip under CI: numba missing" in out
    assert "1 failed, 1 passed, 1 skipped, 1 xfailed, 1 error" in out


def test_a_module_skipped_at_collection_is_an_error_under_ci_only(tmp_path):
    plain = _run(tmp_path, ci=None, source=MODULE_SKIP)
    assert plain.returncode == pytest.ExitCode.NO_TESTS_COLLECTED and "1 skipped" in plain.stdout
    result = _run(tmp_path, ci="true", source=MODULE_SKIP)
    assert result.returncode != 0 and "ERROR test_sample.py" in result.stdout, result.stdout


@pytest.mark.parametrize("reason", ["numba missing or disabled", "no C compiler on this machine",
                                    "needs build/fmus/Setpoint.fmu (make build)",
                                    "pyarrow missing (pip install .[parquet])",
                                    "readelf (binutils) is not installed"])
def test_what_the_project_installs_is_never_expected_missing(reason):
    assert unexpected(reason)


def test_every_expected_skip_says_why():
    assert all(len(e.why) > 20 for e in EXPECTED)
    assert not unexpected("valgrind is not installed (apt-get install valgrind)")
