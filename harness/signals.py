"""SIGINT, SIGTERM and SIGHUP: stop a run between steps, never inside an FMU call.

`deferred_signals()` installs handlers for the three signals. Outside a simulation a signal raises
`RunInterruptedError` at once (extraction, checks). While `simulating()` is active the handler only records
the signal: the FMUs' Python code runs in this interpreter, so a raising handler would surface as a
`KeyboardInterrupt` inside an FMU (fmi2Fatal, after which no instance may even be freed). The master
calls `raise_pending()` between steps; the run then ends like a failed one (observers finished,
rows flushed, components terminated and freed, temporary folders removed). The exit code is
128 + the signal number: 130 (SIGINT), 143 (SIGTERM), 129 (SIGHUP).
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator

from harness.errors import HarnessError

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
_pending: list[int] = []  # signals received while simulating (checked between steps)
#: the same list, public: non-empty once a signal arrived (the master's step loop tests it directly)
received = _pending
_depth = [0]  # > 0 while simulating


class RunInterruptedError(HarnessError):
    """The run was stopped by a signal; `exit_code` is 128 + the signal number."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        self.signal_name = signal.Signals(signum).name
        self.exit_code = 128 + signum
        super().__init__(f"interrupted by {self.signal_name}")


def _handler(signum: int, frame: object) -> None:
    if _depth[0] > 0:
        if signum not in _pending:
            _pending.append(signum)
        return
    raise RunInterruptedError(signum)


def pending() -> bool:
    """True once a signal arrived during the simulation."""
    return bool(_pending)


def raise_pending() -> None:
    """Raise `RunInterruptedError` for the first signal received while simulating (if any)."""
    if _pending:
        raise RunInterruptedError(_pending[0])


@contextlib.contextmanager
def simulating() -> Iterator[None]:
    """While active, signals are recorded instead of raised (see the module docstring)."""
    _depth[0] += 1
    try:
        yield
    finally:
        _depth[0] -= 1


@contextlib.contextmanager
def deferred_signals() -> Iterator[None]:
    """Install the handlers (main thread only; elsewhere nothing changes) and restore them after."""
    try:
        old = {s: signal.signal(s, _handler) for s in SIGNALS}
    except ValueError:  # not the main thread of the main interpreter
        yield
        return
    _pending.clear()
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        _pending.clear()
