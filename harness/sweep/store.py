"""The results table of a sweep: one CSV row per variant, appended and flushed as each task ends.

`results.csv` is the store of record (Parquet, when pyarrow is importable, is written from it at the
end). A row's `key` is the stable hash of its canonical variant dict (`spec.variant_key`); a rerun
of the same sweep reads the stored keys and runs only the others. The file survives interruption:
every row is written with one `write` + `flush` (+ `fsync`), and a torn last line left by a kill
is dropped when the store is opened again.

One row per key: if a key is stored twice (`--retry-failed`; or two writers appending at once,
which the folder lock of `harness.folder_lock` prevents but a lock lost on a shared file system
could not), the last row of that key in the file wins. The file is compacted to one row per key
when the store is opened and again when it is closed; the closing compaction re-reads the file
from disk (not this process's memory), so rows another writer appended are kept, not dropped.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from harness.errors import HarnessError

RESULTS_CSV = "results.csv"
RESULTS_PARQUET = "results.parquet"
DONE_STATUSES = ("ok", "error")


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("nan" if math.isnan(value) else repr(value))
    return str(value)


def _line(columns: Sequence[str], row: dict[str, Any]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([_cell(row.get(c)) for c in columns])
    return buf.getvalue()


class ResultStore:
    """Append-only CSV of result rows keyed by `key`."""

    def __init__(self, out_dir: Path, columns: Sequence[str], lock: Any = None) -> None:
        """Open (or create) `out_dir/results.csv`; `lock` (a `harness.folder_lock.FolderLock`) is
        checked before every append, so a writer that lost its lock stops instead of interleaving."""
        self.out_dir = Path(out_dir)
        self.lock = lock
        self.path = self.out_dir / RESULTS_CSV
        try:
            self.out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise HarnessError(f"cannot create the output folder: {err.strerror}",
                               str(self.out_dir)) from None
        self.rows: dict[str, dict[str, str]] = {}
        self.columns = list(columns)
        self._duplicates = False
        existing = self._read()
        if existing is not None:
            header, rows, torn = existing
            merged = header + [c for c in self.columns if c not in header]
            self.columns = merged
            if merged != header or torn or self._duplicates:
                self._rewrite(self.rows.values())
                self._duplicates = False
        else:
            with open(self.path, "w", encoding="utf-8", newline="") as f:
                f.write(_line(self.columns, {c: c for c in self.columns}))
        self._file = open(self.path, "a", encoding="utf-8", newline="")  # noqa: SIM115

    def _read(self) -> tuple[list[str], list[dict[str, str]], bool] | None:
        if not self.path.exists():
            return None
        try:
            text = self.path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise HarnessError(f"cannot read the stored results: {err}", str(self.path)) from None
        torn = bool(text) and not text.endswith("\n")
        lines = text.splitlines(keepends=True)
        if torn:
            lines = lines[:-1]
        if not lines:
            return None
        reader = csv.reader(lines)
        header = next(reader)
        if "key" not in header or "status" not in header:
            raise HarnessError("not a sweep results table (no key/status columns); choose another --out",
                               str(self.path))
        rows = []
        for values in reader:
            if len(values) != len(header):
                torn = True
                continue
            row = dict(zip(header, values, strict=True))
            if row["key"] in self.rows:
                self._duplicates = True
            self.rows[row["key"]] = row
            rows.append(row)
        return header, rows, torn

    def _rewrite(self, rows: Iterable[dict[str, Any]]) -> None:
        tmp = self.path.with_suffix(".csv.tmp")
        with open(tmp, "w", encoding="utf-8", newline="") as f:
            f.write(_line(self.columns, {c: c for c in self.columns}))
            for row in rows:
                f.write(_line(self.columns, row))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)

    def done(self, retry_failed: bool = False) -> set[str]:
        """Keys whose results are stored (errors too, unless `retry_failed`)."""
        ok = ("ok",) if retry_failed else DONE_STATUSES
        return {k for k, r in self.rows.items() if r.get("status") in ok}

    def append(self, row: dict[str, Any]) -> None:
        """Write one row now (one write, flush and fsync)."""
        if self.lock is not None:
            self.lock.check()
        try:
            replaced = os.stat(self.path).st_ino != os.fstat(self._file.fileno()).st_ino
        except FileNotFoundError:
            replaced = True
        if replaced:  # compacted by another writer: append to the file of record, not the old inode
            self._file.close()
            self._file = open(self.path, "a", encoding="utf-8", newline="")  # noqa: SIM115
            if self._file.tell() == 0:
                self._file.write(_line(self.columns, {c: c for c in self.columns}))
        self._file.write(_line(self.columns, row))
        self._file.flush()
        os.fsync(self._file.fileno())
        self.rows[row["key"]] = {c: _cell(row.get(c)) for c in self.columns}

    def close(self) -> None:
        """Close the file and compact it to one row per key (re-read from disk; the last row wins)."""
        if self._file.closed:
            return
        self._file.close()
        self._duplicates = False
        compact(self.path)

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def compact(path: Path) -> int:
    """Rewrite a results CSV with one row per key (the last row of a key wins, at the place of its
    first row; torn or misaligned lines dropped); returns the number of lines dropped (0: untouched)."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return 0
    lines = text.splitlines(keepends=True)
    if not lines:
        return 0
    if not text.endswith("\n"):
        lines = lines[:-1]
    reader = csv.reader(lines)
    header = next(reader, None)
    if header is None or "key" not in header:
        return 0
    rows: dict[str, dict[str, str]] = {}
    n = 0
    for values in reader:
        n += 1
        if len(values) == len(header):
            row = dict(zip(header, values, strict=True))
            rows[row["key"]] = row
    dropped = n - len(rows) + (len(text.splitlines()) - len(lines))
    if dropped == 0:
        return 0
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(_line(header, {c: c for c in header}))
        for row in rows.values():
            f.write(_line(header, row))
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return dropped


def stored_columns(path: Path) -> list[str] | None:
    """The header of a results CSV that holds at least one row (None: no file or no rows)."""
    try:
        with open(path, encoding="utf-8", newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            first = next(reader, None)
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise HarnessError(f"cannot read the stored results: {err}", str(path)) from None
    return header if header and first else None


def read_results(path: Path) -> list[dict[str, str]]:
    """The rows of a results CSV (strings), last row per key."""
    with open(path, encoding="utf-8", newline="") as f:
        rows = {r["key"]: r for r in csv.DictReader(f)}
    return list(rows.values())


def to_number(text: str) -> float:
    """A CSV cell as a float (NaN if empty or not a number)."""
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def write_parquet(csv_path: Path, numeric: Sequence[str] = ()) -> Path | None:
    """`results.parquet` next to `csv_path` if pyarrow is importable (else None)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    rows = read_results(csv_path)
    if not rows:
        return None
    columns: dict[str, list[Any]] = {}
    for name in rows[0]:
        values = [r[name] for r in rows]
        if name in numeric or all(_is_float(v) for v in values if v != ""):
            columns[name] = [to_number(v) for v in values]
        else:
            columns[name] = values
    out = csv_path.with_name(RESULTS_PARQUET)
    pq.write_table(pa.table(columns), out)
    return out


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
