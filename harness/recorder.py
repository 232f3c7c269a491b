"""The CSV recorder: an observer that streams sampled values to a CSV file as the run goes.

Format: a header `time,component.variable,...`, then one row per recorded communication point
(every `every` base steps, starting with t0). Values are written with Python's shortest
round-trip representation (`repr`), so the file holds exactly the doubles the FMUs returned.
Rows are flushed at least every `flush_seconds` of wall time and when the recorder finishes (also
after a failure or an interruption), so an interrupted run keeps what it computed.

The rows go to a temporary file in the output's folder, `<stem>.partial.<random>.csv`, never to the
output itself: `commit(True)` renames it to the output (atomically, so two runs writing the same
file leave one complete run's file, never a mix), `commit(False)` to `<stem>.partial.csv` (the
rows of a failed or interrupted run; an earlier complete output stays untouched) or removes it
when it holds no row. A process killed outright leaves the `<stem>.partial.<random>.csv`.
"""

from __future__ import annotations

import os
import tempfile
import time as _time
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

import numpy as np

from harness.errors import HarnessError
from harness.master import Execution


class CsvRecorder:
    """Observer: records `component.variable` columns every `every` base steps."""

    def __init__(
        self,
        path: Path,
        variables: Sequence[tuple[str, str]],
        every: int = 1,
        flush_seconds: float = 0.5,
    ) -> None:
        if every < 1:
            raise HarnessError(f"the output interval must be at least one step, got {every} steps")
        self.path = Path(path)
        self.variables = list(variables)
        self.every = int(every)
        self.flush_seconds = flush_seconds
        self.rows = 0
        self._file: TextIO | None = None
        self._ex: Execution | None = None
        self._plan: list[tuple[int, int]] | None = None
        self._arrays: list = []
        self._probes = False
        self._pending: list[str] = []
        self._last_flush = 0.0
        self._tmp: Path | None = None
        self.written: Path | None = None  # the file the rows are in after `commit`

    @property
    def columns(self) -> list[str]:
        return ["time", *(f"{c}.{v}" for c, v in self.variables)]

    def attach(self, execution: Execution) -> None:
        self._ex = execution
        for comp, var in self.variables:
            execution.watch(comp, var)
            if execution.by_name[comp].variables[var].causality != "output":
                self._probes = True
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            prefix = f"{_stem(self.path)}.partial."
            fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=".csv", dir=self.path.parent)
            self._tmp = Path(tmp)
            umask = os.umask(0)
            os.umask(umask)
            os.fchmod(fd, 0o666 & ~umask)
            self._file = open(fd, "w", encoding="utf-8", newline="\n")  # noqa: SIM115
        except OSError as err:
            raise HarnessError(f"cannot write the output file: {err.strerror}", str(self.path)) from None
        self._file.write(",".join(self.columns) + "\n")
        self._file.flush()
        self._last_flush = _time.monotonic()

    def _resolve(self) -> None:
        arrays: list = []
        plan = []
        for comp, var in self.variables:
            arr, idx = self._ex.watched_arrays(comp, var)
            j = next((n for n, a in enumerate(arrays) if a is arr), None)
            if j is None:
                arrays.append(arr)
                j = len(arrays) - 1
            plan.append((j, idx))
        self._arrays, self._plan = arrays, plan
        offsets = np.cumsum([0, *(len(a) for a in arrays)])
        self._flat_index = np.array([offsets[j] + i for j, i in plan], dtype=np.intp)

    def sample(self, k: int, t: float) -> None:
        if k % self.every:
            return
        if self._plan is None:
            self._resolve()
        if self._probes:
            self._ex.refresh_probes()
        values = np.concatenate(self._arrays)[self._flat_index].tolist()
        self._pending.append(repr(t) + "," + ",".join(map(repr, values)) if values else repr(t))
        self.rows += 1
        if len(self._pending) >= 512 or _time.monotonic() - self._last_flush > self.flush_seconds:
            self.flush()

    def flush(self) -> None:
        if self._file is None:
            return
        if self._pending:
            self._file.write("\n".join(self._pending) + "\n")
            self._pending.clear()
        self._file.flush()
        self._last_flush = _time.monotonic()

    def finish(self) -> None:
        try:
            self.flush()
        finally:
            if self._file is not None:
                self._file.close()
                self._file = None

    @property
    def partial_path(self) -> Path:
        return self.path.with_name(f"{_stem(self.path)}.partial.csv")

    def commit(self, complete: bool) -> Path | None:
        """Move the rows to their final name (see the module docstring); the path, or None."""
        self.finish()
        tmp, self._tmp = self._tmp, None
        if tmp is None:
            return self.written
        try:
            if not complete and self.rows == 0:
                tmp.unlink(missing_ok=True)
                return None
            target = self.path if complete else self.partial_path
            os.replace(tmp, target)
        except OSError as err:
            raise HarnessError(f"cannot write the output file: {err.strerror}", str(self.path)) from None
        self.written = target
        return target

    def discard(self) -> None:
        """Remove the temporary file (nothing is kept)."""
        self.finish()
        if self._tmp is not None:
            self._tmp.unlink(missing_ok=True)
            self._tmp = None


def _stem(path: Path) -> str:
    return path.name[:-4] if path.name.lower().endswith(".csv") else path.name


def read_csv(path: Path) -> dict[str, list[float]]:
    """Columns of a recorder CSV file by name (for tests, metrics and plots)."""
    import numpy as np

    with open(path, encoding="utf-8") as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.size == 0:
        return {name: [] for name in header}
    return {name: data[:, i] for i, name in enumerate(header)}
