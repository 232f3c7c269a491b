"""The results store keeps one row per key (the last row of a key wins) even with two writers at once,
and a sweep's key names its master options (an older folder without them is refused, not reused)."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from sweep_support import write_spec

from harness.errors import HarnessError
from harness.sweep import run_sweep
from harness.sweep.store import ResultStore, compact

COLUMNS = ["key", "status", "value"]


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


def test_two_writers_at_once_leave_one_row_per_key_last_row_wins(tmp_path: Path) -> None:
    a = ResultStore(tmp_path, COLUMNS)
    a.append({"key": "k1", "status": "ok", "value": "a1"})
    a.append({"key": "k2", "status": "ok", "value": "a2"})
    b = ResultStore(tmp_path, COLUMNS)  # a second writer (a lock lost on a shared file system)
    assert b.done() == {"k1", "k2"}
    b.append({"key": "k2", "status": "ok", "value": "b2"})
    b.append({"key": "k3", "status": "ok", "value": "b3"})
    a.append({"key": "k4", "status": "ok", "value": "a4"})
    a.close()  # compacts the file: b's handle now points at the replaced file
    b.append({"key": "k5", "status": "ok", "value": "b5"})
    b.close()
    rows = _rows(tmp_path / "results.csv")
    assert [(r["key"], r["value"]) for r in rows] == [
        ("k1", "a1"), ("k2", "b2"), ("k3", "b3"), ("k4", "a4"), ("k5", "b5")]


def test_a_file_with_duplicate_keys_is_compacted_when_opened(tmp_path: Path) -> None:
    path = tmp_path / "results.csv"
    path.write_text("key,status,value\nk1,error,first\nk2,ok,x\nk1,ok,second\nk3,ok,torn", encoding="utf-8")
    store = ResultStore(tmp_path, COLUMNS)
    assert [(r["key"], r["value"]) for r in _rows(path)] == [("k1", "second"), ("k2", "x")]
    assert store.done() == {"k1", "k2"}
    store.close()
    assert compact(path) == 0, "nothing left to compact"


GRID = """
[sweep]
stop_time = 0.1
[grid]
"platform.wn" = [30.0, 60.0]
"""


def test_other_master_options_are_other_variants(tmp_path: Path, toy_ssp: Path) -> None:
    spec = write_spec(tmp_path, GRID)
    out = tmp_path / "out"
    gs = run_sweep(toy_ssp, spec, out, workers=0, progress=False)
    jac = run_sweep(toy_ssp, spec, out, workers=0, progress=False, algorithm="jacobi")
    assert (gs.n_run, jac.n_run, jac.n_skipped) == (2, 2, 0), "not reused from the Gauss-Seidel rows"
    again = run_sweep(toy_ssp, spec, out, workers=0, progress=False, algorithm="jacobi")
    assert (again.n_run, again.n_skipped) == (0, 2)
    rows = _rows(out / "results.csv")
    assert len(rows) == 4 and len({r["key"] for r in rows}) == 4
    assert sorted(r["algorithm"] for r in rows) == ["gauss-seidel"] * 2 + ["jacobi"] * 2
    assert {r["key"] for r in rows if r["algorithm"] == "jacobi"} == {r["key"] for r in again.rows}


def test_a_folder_of_an_older_sweep_is_refused_and_left_readable(tmp_path: Path, toy_ssp: Path) -> None:
    spec = write_spec(tmp_path, GRID)
    out = tmp_path / "old"
    out.mkdir()
    old = "key,scenario,platform.wn,stop_time,step,status,error\n0123456789abcdef,toy,30.0,0.1,0.001,ok,\n"
    (out / "results.csv").write_text(old, encoding="utf-8")
    with pytest.raises(HarnessError) as info:
        run_sweep(toy_ssp, spec, out, workers=0, progress=False)
    text = str(info.value)
    assert text.startswith(f"{out / 'results.csv'}: the stored rows come from an earlier harness sweep")
    assert "master options" in text and "another --out" in text and "\n" not in text
    assert (out / "results.csv").read_text(encoding="utf-8") == old
    assert not (out / ".harness.lock").exists()
