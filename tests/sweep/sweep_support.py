"""Fixtures of the sweep tests: the toy archive (built once) and one 2-worker LocalCluster per session."""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from toy_archive import build_toy_archive, build_toy_fmus  # noqa: E402


@pytest.fixture(scope="session")
def toy_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return build_toy_fmus(tmp_path_factory.mktemp("sweep_toy_fmus"))


@pytest.fixture(scope="session")
def toy_ssp(tmp_path_factory: pytest.TempPathFactory, toy_fmus: dict[str, Path]) -> Path:
    """Toy archive: setpoint step 0 -> 1 at 0.05 s into a 2nd-order servo, stop 0.3 s, step 1 ms."""
    return build_toy_archive(tmp_path_factory.mktemp("sweep_toy"), fmus=toy_fmus, stop_time=0.3)


@pytest.fixture(scope="session")
def scheduler() -> str:
    """Address of a 2-worker LocalCluster (one single-threaded process each) shared by the tests."""
    from distributed import LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    yield cluster.scheduler_address
    cluster.close()


def write_spec(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path
