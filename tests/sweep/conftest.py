"""Fixtures of tests/sweep: defined in sweep_support.py (a uniquely named module that tests import)."""

from sweep_support import *  # noqa: F403
