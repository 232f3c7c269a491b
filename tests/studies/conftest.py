"""Fixtures of tests/studies: the built scenario archives (skip when `make build` has not run)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:  # `studies` is importable from the checkout even before it is installed
    sys.path.insert(0, str(REPO))


def archive_path(name: str) -> Path:
    path = REPO / "build" / "ssp" / f"{name}.ssp"
    if not path.is_file():
        pytest.skip(f"{path} not built yet (make build)")
    return path


@pytest.fixture(scope="session")
def built_archive():
    """`built_archive(name)`: the path of build/ssp/<name>.ssp (skips when not built)."""
    return archive_path


@pytest.fixture
def step_rate() -> Path:
    return archive_path("step_rate")


@pytest.fixture
def step_force() -> Path:
    return archive_path("step_force")


@pytest.fixture
def step_force_ff() -> Path:
    return archive_path("step_force_ff")
