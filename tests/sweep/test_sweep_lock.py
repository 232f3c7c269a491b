"""One sweep per results folder, on a real Dask cluster on loopback (a `dask scheduler` and a
`dask worker` with two processes, started and stopped here): a second sweep into the folder is
refused in one line while the first runs; the first is killed (SIGKILL) mid-sweep; the resumed sweep
takes over its lock and the table holds every variant exactly once."""

from __future__ import annotations

import csv
import json
import os
import random
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from sweep_support import write_spec

ROOT = Path(__file__).resolve().parents[2]
HARNESS = [sys.executable, "-c", "import sys; from harness.cli import main; sys.exit(main())"]
#: 16 variants of ~4000 steps each (a few tenths of a second to a second per variant here).
SPEC = """
[sweep]
stop_time = 4.0
[grid]
"platform.wn" = [30.0, 40.0, 50.0, 60.0]
"platform.zeta" = [0.5, 0.7, 0.9, 1.2]
"""
N = 16


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)


@pytest.fixture(scope="module")
def loopback_cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A scheduler and one `dask worker` of two single-threaded processes on 127.0.0.1 (bounded:
    the scheduler ends itself after 5 min idle, the workers when it is gone)."""
    tmp = tmp_path_factory.mktemp("loopback_cluster")
    info = tmp / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False"}
    dask = [sys.executable, "-m", "dask"]
    procs = [subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(info), "--idle-timeout", "300"],
                              cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)]
    try:
        deadline = time.monotonic() + 60
        while not info.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        procs.append(subprocess.Popen(
            [*dask, "worker", address, "--nworkers", "2", "--nthreads", "1", "--no-dashboard",
             "--host", "127.0.0.1", "--death-timeout", "30", "--local-directory", str(tmp / "workers")],
            cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True))
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for proc in reversed(procs):
            _stop(proc)


def _args(toy_ssp: Path, spec: Path, out: Path, address: str) -> list[str]:
    return [*HARNESS, "sweep", str(toy_ssp), str(spec), "--out", str(out), "--scheduler", address, "--quiet"]


def _sweep(toy_ssp: Path, spec: Path, out: Path, address: str) -> subprocess.Popen:
    return subprocess.Popen(_args(toy_ssp, spec, out, address), cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def _run(toy_ssp: Path, spec: Path, out: Path, address: str,
         timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(_args(toy_ssp, spec, out, address), cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)


def _keys(path: Path) -> list[str]:
    if not path.is_file():
        return []
    with open(path, encoding="utf-8", newline="") as f:
        return [r["key"] for r in csv.DictReader(f)]


def _wait_rows(path: Path, n: int, proc: subprocess.Popen, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while len(_keys(path)) < n and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)


def test_second_sweep_refused_killed_sweep_resumed_each_key_once(tmp_path: Path, toy_ssp: Path,
                                                                  loopback_cluster: str) -> None:
    spec = write_spec(tmp_path, SPEC)
    out = tmp_path / "out"
    table = out / "results.csv"
    first = _sweep(toy_ssp, spec, out, loopback_cluster)
    try:
        _wait_rows(table, 1, first)
        assert first.poll() is None, first.communicate()[1][-2000:]
        second = _run(toy_ssp, spec, out, loopback_cluster, timeout=120)
        assert second.returncode == 1
        assert second.stderr.count("\n") == 1, second.stderr
        assert second.stderr.startswith(f"harness: error: {out}: in use by harness sweep (pid {first.pid} "
                                        f"on {socket.gethostname()}, started 20")
        assert "resuming" not in second.stderr and second.stdout == ""
        stored = _keys(table)
        assert first.poll() is None and len(stored) < N, "the first sweep is still running"
        first.send_signal(signal.SIGKILL)
        first.wait(timeout=30)
    finally:
        _stop(first)
    stored = _keys(table)
    assert 1 <= len(stored) < N and len(set(stored)) == len(stored)
    assert (out / ".harness.lock").is_file(), "the killed sweep's lock is left behind"

    resumed = _run(toy_ssp, spec, out, loopback_cluster)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert f"taking over the lock of {out} from harness sweep (pid {first.pid}" in resumed.stderr
    assert f"its process {first.pid} " in resumed.stderr
    assert f"resuming: {len(stored)} of {N} variants already stored" in resumed.stderr
    keys = _keys(table)
    assert len(keys) == N and len(set(keys)) == N, "every variant exactly once"
    assert keys[:len(stored)] == stored, "the rows stored before the kill are kept"
    assert not (out / ".harness.lock").exists()


@pytest.mark.slow
def test_kills_and_concurrent_starts_in_any_order_store_each_key_once(tmp_path: Path, toy_ssp: Path,
                                                                       loopback_cluster: str) -> None:
    """Rounds of two sweeps started together into one folder, the holder killed at a random moment,
    then a last run to the end: never a key twice, and every variant stored."""
    spec = write_spec(tmp_path, SPEC)
    out = tmp_path / "out"
    table = out / "results.csv"
    rng = random.Random(26)
    refused = 0
    for _ in range(3):
        procs = [_sweep(toy_ssp, spec, out, loopback_cluster)]
        time.sleep(rng.uniform(0.0, 0.5))
        procs.append(_sweep(toy_ssp, spec, out, loopback_cluster))
        try:
            n = len(_keys(table))
            _wait_rows(table, n + rng.randint(1, 3), procs[0])
            for proc in procs:
                if proc.poll() is None:
                    proc.send_signal(signal.SIGKILL)
                proc.wait(timeout=60)
            codes = [p.returncode for p in procs]
            refused += sum(c == 1 for c in codes)
            errors = [p.stderr.read() for p in procs]
            assert all(c in (1, -signal.SIGKILL, 0) for c in codes), errors
            assert all("in use by harness sweep" in e for c, e in zip(codes, errors, strict=True) if c == 1)
        finally:
            for proc in procs:
                _stop(proc)
        keys = _keys(table)
        assert len(keys) == len(set(keys)), "no key twice after a round"
    assert refused >= 2, "the concurrent starts were refused"
    final = _run(toy_ssp, spec, out, loopback_cluster)
    assert final.returncode == 0, final.stderr[-2000:]
    keys = _keys(table)
    assert len(keys) == N and len(set(keys)) == N
