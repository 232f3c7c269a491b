"""The recorder: an observer that streams sampled values to a file as the run goes.

The format is chosen by the output's extension (`FORMATS`):

* `.csv`: a header `time,component.variable,...`, then one row per recorded communication point
  (every `every` base steps, starting with t0). Values are written with Python's shortest
  round-trip representation (`repr`), so the file holds exactly the doubles the FMUs returned.
* `.parquet` (needs pyarrow, `pip install 'stewart-cosim[parquet]'`): the same columns, one row
  group per block; Real columns float64, Integer int32, Boolean bool; each column's unit from the
  modelDescription in its field metadata (`unit`).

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
from collections.abc import Sequence
from pathlib import Path
from typing import BinaryIO

import numpy as np

from harness import csv_text, row_gather
from harness.errors import HarnessError
from harness.master.protocols import ObservedExecution

#: Output extensions -> (format name, the module it needs, the pip extra that installs it).
FORMATS: dict[str, tuple[str, str | None, str | None]] = {
    ".csv": ("csv", None, None),
    ".parquet": ("parquet", "pyarrow", "parquet"),
}
#: Rows per block: a CSV block is flushed at this size (or after `flush_seconds`); a Parquet block
#: is one row group of about a million values.
CSV_BLOCK_ROWS = 512
PARQUET_BLOCK_VALUES = 1 << 20


def output_format(path: Path) -> str:
    """The format of an output path by its extension; HarnessError naming --output if unknown or
    if the format's optional dependency is missing (checked before a run starts)."""
    ext = Path(path).suffix.lower()
    if ext not in FORMATS:
        known = ", ".join(FORMATS)
        raise HarnessError(f"unknown output format {Path(path).suffix or '(none)'!r} (one of {known})",
                           "--output", str(path))
    name, module, extra = FORMATS[ext]
    if module is not None:
        import importlib.util

        if importlib.util.find_spec(module) is None:
            raise HarnessError(f"the {ext} output needs {module}: pip install 'stewart-cosim[{extra}]'",
                               "--output", str(path))
    return name


class Recorder:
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
        self.format = output_format(self.path)
        self.variables = list(variables)
        self.every = int(every)
        self.flush_seconds = flush_seconds
        self.rows = 0
        self._sink: _CsvSink | _ParquetSink | None = None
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
                self._sink = _CsvSink(fd, self.columns)
            else:
                os.close(fd)
                self._sink = _ParquetSink(self._tmp, self.columns, [i.type for i in infos],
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
            self._sink.write(self._times[: self._n], self._values[: self._n])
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


class _CsvSink:
    """Rows as CSV text: float64 blocks through the compiled formatter (harness.csv_text, the same
    bytes as `repr`), other blocks (every recorded variable an Integer or Boolean) and all blocks
    without numba by one `%` of a repeated row format (`%r` per value)."""

    def __init__(self, fd: int, columns: Sequence[str]) -> None:
        self._file: BinaryIO = open(fd, "wb")  # noqa: SIM115
        self._file.write((",".join(columns) + "\n").encode("utf-8"))
        self._file.flush()
        self._row = "%r" + ",%r" * (len(columns) - 1) + "\n"
        self._buf: np.ndarray | None = None

    def write(self, times: np.ndarray, values: np.ndarray) -> None:
        if csv_text.AVAILABLE and values.dtype == np.float64:
            self._buf, end = csv_text.format_into(times, values, self._buf)
            self._file.write(memoryview(self._buf)[:end])
        else:
            self._file.write(format_rows(times, values, self._row).encode("ascii"))

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        self._file.close()


def format_rows(times: np.ndarray, values: np.ndarray, row: str | None = None) -> str:
    """CSV lines of a block: `repr` of each time (float) and value (its dtype's Python scalar)."""
    n, m = values.shape
    row = row or "%r" + ",%r" * m + "\n"
    if m == 0:
        return "".join(row % t for t in times.tolist())
    flat: list[object] = [None] * (n * (m + 1))
    flat[:: m + 1] = times.tolist()
    for j in range(m):
        flat[j + 1 :: m + 1] = values[:, j].tolist()
    return (row * n) % tuple(flat)


#: FMI type -> (pyarrow type name, numpy dtype) of a Parquet column.
_PARQUET_TYPES = {
    "Real": ("float64", np.float64),
    "Integer": ("int32", np.int32),
    "Boolean": ("bool_", np.bool_),
}


class _ParquetSink:
    """Rows as Parquet row groups (pyarrow); the footer is written by `close`."""

    def __init__(self, path: Path, columns: Sequence[str], types: Sequence[str],
                 units: Sequence[str | None]) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        self._pa = pa
        fields = [pa.field("time", pa.float64(), metadata={"unit": "s"})]
        for name, kind, unit in zip(columns[1:], types, units, strict=True):
            fields.append(pa.field(name, getattr(pa, _PARQUET_TYPES[kind][0])(),
                                   metadata={"unit": unit} if unit else None))
        self._schema = pa.schema(fields)
        self._dtypes = [_PARQUET_TYPES[kind][1] for kind in types]
        # no dictionary encoding: sampled doubles rarely repeat, and trying costs 5x the writing
        self._writer = pq.ParquetWriter(str(path), self._schema, use_dictionary=False)

    def write(self, times: np.ndarray, values: np.ndarray) -> None:
        pa = self._pa
        columns = values.T.copy()
        arrays = [pa.array(times)]
        for j, dtype in enumerate(self._dtypes):
            arrays.append(pa.array(columns[j].astype(dtype, copy=False)))
        self._writer.write_batch(pa.record_batch(arrays, schema=self._schema))

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self._writer.close()


def _stem(path: Path) -> str:
    ext = path.suffix
    return path.name[: -len(ext)] if ext.lower() in FORMATS else path.name


def read_csv(path: Path) -> dict[str, list[float]]:
    """Columns of a recorder CSV file by name (for tests, metrics and plots)."""
    with open(path, encoding="utf-8") as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.size == 0:
        return {name: [] for name in header}
    return {name: data[:, i] for i, name in enumerate(header)}


def read_output(path: Path) -> dict[str, np.ndarray]:
    """Columns of a recorder output of any format (by extension) by name, as float arrays."""
    if output_format(Path(path)) == "csv":
        return {k: np.asarray(v, dtype=float) for k, v in read_csv(path).items()}
    import pyarrow.parquet as pq

    table = pq.read_table(str(path))
    return {name: table.column(name).to_numpy().astype(float) for name in table.column_names}
