"""Fixtures of tests/host: defined in host_support.py (a uniquely named module that tests import)."""

from host_support import *  # noqa: F403
