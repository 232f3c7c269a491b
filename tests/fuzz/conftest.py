"""Fixtures of tests/fuzz: defined in fuzz_support.py (a uniquely named module that tests import)."""

from fuzz_support import *  # noqa: F403
