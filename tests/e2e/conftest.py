"""Fixtures of tests/e2e: defined in e2e_support.py (a uniquely named module that tests import)."""

from e2e_support import *  # noqa: F403
