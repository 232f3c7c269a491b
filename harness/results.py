"""The recorded formats, read and written in one place: CSV and Parquet.

* `.csv`: a header `time,component.variable,...`, then one row per recorded communication point.
  Values are written with Python's shortest round-trip representation (`repr`), so the file holds
  exactly the doubles the FMUs returned: float64 blocks through the compiled formatter
  (`harness.csv_text`, the same bytes as `repr`), other blocks (every column an Integer or Boolean)
  and all blocks without numba by one `%` of a repeated row format (`%r` per value).
* `.parquet` (needs pyarrow, `pip install 'stewart-cosim[parquet]'`): the same columns, one row
  group per block; Real columns float64, Integer int32, Boolean bool; each column's unit from the
  modelDescription in its field metadata (`unit`).

Writers: `CsvWriter`, `ParquetWriter` (blocks of rows: `write(times, values)`), `write_columns`
(a whole table at once). Readers: `read_csv`, `read_output` (any format, by extension).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import BinaryIO

import numpy as np

from harness import csv_text
from harness.errors import HarnessError

#: Output extensions -> (format name, the module it needs, the pip extra that installs it).
FORMATS: dict[str, tuple[str, str | None, str | None]] = {
    ".csv": ("csv", None, None),
    ".parquet": ("parquet", "pyarrow", "parquet"),
}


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


class CsvWriter:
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


class ParquetWriter:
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
        # no dictionary encoding: sampled doubles rarely repeat, and trying costs more than the writing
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


def write_columns(path: Path | str, columns: Mapping[str, np.ndarray]) -> Path:
    """Write a whole table of Real columns, the first being the time, in the format of `path`'s
    extension (the bytes `harness run` writes for the same values)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    names = list(columns)
    times = np.asarray(columns[names[0]], dtype=np.float64)
    values = np.empty((len(times), len(names) - 1))
    for j, name in enumerate(names[1:]):
        values[:, j] = columns[name]
    writer: CsvWriter | ParquetWriter
    if output_format(path) == "csv":
        writer = CsvWriter(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666), names)
    else:
        writer = ParquetWriter(path, names, ["Real"] * (len(names) - 1), [None] * (len(names) - 1))
    try:
        writer.write(times, values)
    finally:
        writer.close()
    return path


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """Columns of a recorded CSV file by name, as float arrays (a file without rows: empty lists)."""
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
