"""The recorder: an observer that streams sampled values to a file as the run goes.

The format is chosen by the output's extension; the formats are `harness.results`'s (CSV: one row
per recorded communication point, every `every` base steps starting with t0; Parquet).

`keep`: columns whose samples the recorder also keeps in memory (`samples()`), so that what the
run computes from its own samples (metrics, the plot) does not read its file back; one copy per
block, not per row.

`sample` copies the values into a preallocated block (no formatting; one compiled call per row,
harness.row_gather, or numpy without numba); a full block, or one older than `flush_seconds` of
wall time, is written (CSV: formatted in one compiled pass into one reused byte buffer,
harness.csv_text, written and flushed), and so is the rest when the recorder finishes (also
after a failure or an interruption), so an interrupted run keeps every complete row it computed.

The rows go to a temporary file in the output's folder, `<stem>.partial.<random><ext>`, never to
the output itself: `commit(True)` renames it to the output (atomically, so two runs writing the
same file leave one complete run's file, never a mix), `commit(False)` to `<stem>.partial<ext>`
(the rows of a failed or interrupted run; an earlier complete output stays untouched) or removes
it when it holds no row. A process killed outright leaves the `<stem>.partial.<random><ext>`: a
CSV one holds every row flushed before the kill; a Parquet one has no footer (Parquet writes it
at the end) and cannot be read.
"""

from __future__ import annotations

import os
import tempfile
import time as _time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from harness import row_gather
from harness.errors import HarnessError
from harness.master.protocols import ObservedExecution
from harness.results import (
    FORMATS,
    CsvWriter,
    ParquetWriter,
    format_rows,
    output_format,
    read_csv,
    read_output,
)

__all__ = [
    "CSV_BLOCK_ROWS",
    "FORMATS",
    "PARQUET_BLOCK_VALUES",
    "CsvRecorder",
    "Recorder",
    "format_rows",
    "output_format",
    "read_csv",
    "read_output",
]

#: Rows per block: a CSV block is flushed at this size (or after `flush_seconds`); a Parquet block
#: is one row group of about a million values.
CSV_BLOCK_ROWS = 512
PARQUET_BLOCK_VALUES = 1 << 20


class Recorder:
    """Observer: records `component.variable` columns every `every` base steps."""

    def __init__(
        self,
        path: Path,
        variables: Sequence[tuple[str, str]],
        every: int = 1,
        flush_seconds: float = 0.5,
        keep: Sequence[str] | Callable[[str], bool] = (),
    ) -> None:
        if every < 1:
            raise HarnessError(f"the output interval must be at least one step, got {every} steps")
        self.path = Path(path)
        self.format = output_format(self.path)
        self.variables = list(variables)
        self.every = int(every)
        self.flush_seconds = flush_seconds
        self.rows = 0
        wanted = keep if callable(keep) else set(keep).__contains__
        #: (column name, position in a row of values) of the kept columns; the time is always kept
        self._keep = [(c, j) for j, c in enumerate(self.columns[1:]) if wanted(c)]
        self._keep_index = np.array([j for _c, j in self._keep], dtype=np.intp)
        self._kept: list[tuple[np.ndarray, np.ndarray]] = []
        self._sink: CsvWriter | ParquetWriter | None = None
        self._ex: ObservedExecution | None = None
        self._arrays: list[np.ndarray] = []
        self._flat_index: np.ndarray | None = None
        self._identity = False
        self._plan: np.ndarray | None = None  # the compiled row copy's plan (harness.row_gather)
        self._gather = row_gather.gather
        self._block_rows = 0
        self._probes = False
        self._times = np.empty(0)
        self._values = np.empty((0, 0))
        self._cat = np.empty(0)
        self._n = 0
        self._last_flush = 0.0
        self._tmp: Path | None = None
        self.written: Path | None = None  # the file the rows are in after `commit`

    @property
    def columns(self) -> list[str]:
        return ["time", *(f"{c}.{v}" for c, v in self.variables)]

    @property
    def suffix(self) -> str:
        return self.path.suffix

    def attach(self, execution: ObservedExecution) -> None:
        self._ex = execution
        for comp, var in self.variables:
            execution.watch(comp, var)
            if execution.variables(comp)[var].causality != "output":
                self._probes = True
        infos = [execution.variables(c)[v] for c, v in self.variables]
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            prefix = f"{_stem(self.path)}.partial."
            fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=self.suffix, dir=self.path.parent)
            self._tmp = Path(tmp)
            umask = os.umask(0)
            os.umask(umask)
            os.fchmod(fd, 0o666 & ~umask)
            if self.format == "csv":
                self._sink = CsvWriter(fd, self.columns)
            else:
                os.close(fd)
                self._sink = ParquetWriter(self._tmp, self.columns, [i.type for i in infos],
                                          [i.unit for i in infos])
        except OSError as err:
            raise HarnessError(f"cannot write the output file: {err.strerror}", str(self.path)) from None
        self._last_flush = _time.monotonic()

    def _resolve(self) -> None:
        arrays: list[np.ndarray] = []
        plan = []
        for comp, var in self.variables:
            arr, idx = self._ex.watched_arrays(comp, var)
            j = next((n for n, a in enumerate(arrays) if a is arr), None)
            if j is None:
                arrays.append(arr)
                j = len(arrays) - 1
            plan.append((j, idx))
        self._arrays = arrays
        offsets = np.cumsum([0, *(len(a) for a in arrays)])
        self._flat_index = np.array([offsets[j] + i for j, i in plan], dtype=np.intp)
        # the dtype np.concatenate gives (float64 as soon as one Real is recorded): the CSV text of
        # the values is that of this dtype's Python scalars, as it always was
        dtype = np.result_type(*arrays) if arrays else np.float64
        block = CSV_BLOCK_ROWS if self.format == "csv" else max(1, PARQUET_BLOCK_VALUES // len(self.columns))
        self._cat = np.empty(int(offsets[-1]), dtype=dtype)
        self._times = np.empty(block)
        self._values = np.empty((block, len(self.variables)), dtype=dtype)
        # the common case: the columns are the watched arrays one after the other
        self._identity = bool(np.array_equal(self._flat_index, np.arange(len(self._cat))))
        if dtype == np.float64 and row_gather.gather is not None:
            self._plan = row_gather.plan(arrays, plan, self._times, self._values)
            self._gather = row_gather.gather
        self._block_rows = block

    def sample(self, k: int, t: float) -> None:
        if k % self.every:
            return
        if self._probes:
            self._ex.refresh_probes()
        n = self._n
        plan = self._plan
        if plan is not None:
            self._gather(plan, n, t)
        else:
            self._copy_row(n, t)
        self._n = n = n + 1
        self.rows += 1
        if n == self._block_rows or _time.monotonic() - self._last_flush > self.flush_seconds:
            self.flush()

    def _copy_row(self, n: int, t: float) -> None:
        """Row n of the block by numpy (without numba, or a dtype the compiled copy does not
        know); the first row also resolves the columns' arrays."""
        if self._flat_index is None:
            self._resolve()
            if self._plan is not None:
                self._gather(self._plan, n, t)
                return
        self._times[n] = t
        if self._identity and self._arrays:
            np.concatenate(self._arrays, out=self._values[n])
        elif self._arrays:
            np.concatenate(self._arrays, out=self._cat)
            self._values[n] = self._cat[self._flat_index]

    def flush(self) -> None:
        if self._sink is None:
            return
        if self._n:
            times, values = self._times[: self._n], self._values[: self._n]
            self._sink.write(times, values)
            if self._keep:
                self._kept.append((times.copy(), values[:, self._keep_index]))
            self._n = 0
        self._sink.flush()
        self._last_flush = _time.monotonic()

    def finish(self) -> None:
        try:
            self.flush()
        finally:
            if self._sink is not None:
                self._sink.close()
                self._sink = None

    def samples(self) -> dict[str, np.ndarray]:
        """The kept columns (and `time`) of every row written so far, by name."""
        if not self._keep:
            return {}
        times = np.concatenate([t for t, _v in self._kept]) if self._kept else np.empty(0)
        values = (np.concatenate([v for _t, v in self._kept]) if self._kept
                  else np.empty((0, len(self._keep))))
        return {"time": times, **{c: values[:, i] for i, (c, _j) in enumerate(self._keep)}}

    @property
    def partial_path(self) -> Path:
        return self.path.with_name(f"{_stem(self.path)}.partial{self.suffix}")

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


#: The recorder's name before it wrote other formats than CSV.
CsvRecorder = Recorder


def _stem(path: Path) -> str:
    ext = path.suffix
    return path.name[: -len(ext)] if ext.lower() in FORMATS else path.name


