"""Test-wide settings: the extraction cache of `harness run` (harness/extract_cache.py) in a folder
of the test session, so tests neither read nor fill the user's cache; under CI an unexpected skip
fails (tests/expected_skips.py)."""

from __future__ import annotations

import os
import tempfile

from expected_skips import pytest_make_collect_report, pytest_runtest_makereport  # noqa: F401

from harness.extract_cache import CACHE_ENV

os.environ[CACHE_ENV] = tempfile.mkdtemp(prefix="stewart_cosim_test_cache_")
