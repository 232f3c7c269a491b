"""The Dask cluster of a sweep: an embedded LocalCluster (one single-threaded worker process per core)
or an existing cluster at a scheduler address."""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from harness.errors import HarnessError

#: Worker settings of the embedded cluster (give them to remote workers as DASK_* environment
#: variables, see docs/SWEEP.md).
WORKER_CONFIG = {"distributed.worker.profile.enabled": False}


def default_workers() -> int:
    """One worker per core available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _check_address(address: str) -> str:
    text = address.strip()
    if not text:
        raise HarnessError("empty scheduler address", "--scheduler")
    if "://" not in text:
        text = f"tcp://{text}"
    rest = text.split("://", 1)[1]
    host, _, port = rest.rpartition(":")
    if not host or not port.isdigit():
        raise HarnessError(f"{address!r} is not a scheduler address (tcp://HOST:PORT)", "--scheduler")
    return text


def probe_scheduler(address: str, timeout: float = 5.0) -> str:
    """Check that a TCP connection to the scheduler can be opened (fast, before anything is written)."""
    import socket

    text = _check_address(address)
    scheme, rest = text.split("://", 1)
    if scheme not in ("tcp", "tls"):
        return text  # other transports (inproc, ucx, ws) are left to distributed
    host, _, port = rest.rpartition(":")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            pass
    except OSError as err:
        raise HarnessError(f"cannot reach the Dask scheduler at {text}: {err.strerror or err}",
                           "--scheduler") from None
    return text


@contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None,
                timeout: float = 10.0) -> Iterator[Any]:
    """A connected `distributed.Client`; the LocalCluster (if any) is closed on exit.

    Unreachable scheduler addresses raise a one-line HarnessError after `timeout` seconds.
    """
    from distributed import Client, LocalCluster

    if scheduler is not None:
        address = _check_address(scheduler)
        try:
            client = Client(address, timeout=f"{timeout}s", set_as_default=False)
        except (OSError, TimeoutError) as err:
            raise HarnessError(f"cannot reach the Dask scheduler at {address}: "
                               f"{' '.join(str(err).split()) or type(err).__name__}", "--scheduler") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = default_workers() if workers is None else workers
    if n < 1:
        raise HarnessError(f"--workers must be at least 1, got {n}", "--workers")
    import dask

    # The statistical profiler of each worker samples the task thread's stack every 10 ms under the
    # GIL; variants are pure-Python FMU code, so it costs them several percent: off.
    with dask.config.set(WORKER_CONFIG):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
    try:
        client = Client(cluster, set_as_default=False)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()
