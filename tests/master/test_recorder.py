"""The recorder: CSV bytes as the former code wrote them, round trips through each format's own
reader bit for bit, every complete row kept after a failure or a kill, clear format errors."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from recorder_support import StandInExecution

from harness.errors import HarnessError
from harness.recorder import FORMATS, Recorder, output_format, read_output

HAS_PYARROW = importlib.util.find_spec("pyarrow") is not None
needs_pyarrow = pytest.mark.skipif(not HAS_PYARROW, reason="pyarrow missing (pip install .[parquet])")

SPEC = {
    "a": [("x", "Real", "m"), ("n", "Integer", None), ("on", "Boolean", None), ("v", "Real", "m/s")],
    "b": [("f", "Real", "N")],
}
VARIABLES = [("b", "f"), ("a", "v"), ("a", "x"), ("a", "n"), ("a", "on")]  # not in block order
SPECIAL = [0.0, -0.0, 5e-324, -2.2250738585072014e-308, 1e16, 9.999999999999999e-05, 1e300, 0.1]


def feed(rec: Recorder, n_rows: int, seed: int = 1, every: int = 1) -> list[tuple[float, list]]:
    """Attach to a stand-in execution and sample n_rows * every steps; the rows the recorder saw."""
    ex = StandInExecution(SPEC)
    rec.attach(ex)
    rng = np.random.default_rng(seed)
    fed = []
    for k in range(n_rows * every):
        t = 0.0 + k * 1e-4
        f = float(rng.standard_normal() * 10.0 ** rng.integers(-30, 30))
        v = SPECIAL[k % len(SPECIAL)]
        values = {("b", "f"): f, ("a", "v"): v, ("a", "x"): float(k) / 3, ("a", "n"): k - 7,
                  ("a", "on"): k % 2}
        ex.publish(values)
        rec.sample(k, t)
        if k % every == 0:
            fed.append((t, [values[key] for key in VARIABLES]))
    return fed


def old_csv(columns: list[str], fed: list[tuple[float, list]]) -> bytes:
    """The former recorder's text: values through np.concatenate (float64 as soon as one Real is
    recorded) and `repr`, one row per line."""
    lines = [",".join(columns)]
    for t, values in fed:
        as_recorded = np.array(values, dtype=np.float64).tolist()
        lines.append(repr(t) + "," + ",".join(map(repr, as_recorded)))
    return ("\n".join(lines) + "\n").encode()


def bits(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float64).view(np.uint64)


@pytest.mark.parametrize("n_rows", [0, 1, 700, 1500])  # none, one, and more than one block
def test_csv_bytes_equal_the_former_recorder(tmp_path, n_rows):
    rec = Recorder(tmp_path / "out.csv", VARIABLES, every=1)
    fed = feed(rec, n_rows)
    assert rec.commit(True) == tmp_path / "out.csv"
    assert (tmp_path / "out.csv").read_bytes() == old_csv(rec.columns, fed)
    assert rec.rows == n_rows and sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]


def test_csv_of_integers_only_keeps_integer_text(tmp_path):
    rec = Recorder(tmp_path / "i.csv", [("a", "n"), ("a", "on")])
    ex = StandInExecution(SPEC)
    rec.attach(ex)
    for k in range(3):
        ex.publish({("a", "n"): -k, ("a", "on"): 1})
        rec.sample(k, k * 0.5)
    rec.commit(True)
    assert (tmp_path / "i.csv").read_text() == "time,a.n,a.on\n0.0,0,1\n0.5,-1,1\n1.0,-2,1\n"


def test_csv_round_trip_bit_for_bit_every_second_step(tmp_path):
    rec = Recorder(tmp_path / "r.csv", VARIABLES, every=2)
    fed = feed(rec, 300, every=2)
    rec.commit(True)
    lines = (tmp_path / "r.csv").read_text().splitlines()[1:]
    back = np.array([[float(x) for x in line.split(",")] for line in lines])
    expected = np.array([[t, *values] for t, values in fed], dtype=np.float64)
    assert np.array_equal(bits(back), bits(expected))


@needs_pyarrow
def test_parquet_round_trip_bit_for_bit_with_types_and_units(tmp_path):
    import pyarrow.parquet as pq

    import harness.recorder as recorder_module

    rec = Recorder(tmp_path / "r.parquet", VARIABLES)
    old = recorder_module.PARQUET_BLOCK_VALUES
    recorder_module.PARQUET_BLOCK_VALUES = 600  # 100 rows a row group: more than one block
    try:
        fed = feed(rec, 450)
    finally:
        recorder_module.PARQUET_BLOCK_VALUES = old
    rec.commit(True)
    table = pq.read_table(tmp_path / "r.parquet")
    assert table.column_names == rec.columns
    assert pq.ParquetFile(tmp_path / "r.parquet").metadata.num_row_groups == 5
    assert [str(f.type) for f in table.schema] == ["double", "double", "double", "double", "int32", "bool"]
    units = [(f.metadata or {}).get(b"unit") for f in table.schema]
    assert units == [b"s", b"N", b"m/s", b"m", None, None]
    assert np.array_equal(bits(table.column("time").to_numpy()), bits([t for t, _ in fed]))
    for j, name in enumerate(rec.columns[1:]):
        got = table.column(name).to_numpy()
        want = [values[j] for _, values in fed]
        if got.dtype == np.float64:
            assert np.array_equal(bits(got), bits(want)), name
        else:
            assert got.tolist() == [type(got.tolist()[0])(w) for w in want], name
    assert np.array_equal(bits(read_output(tmp_path / "r.parquet")["b.f"]), bits([v[0] for _, v in fed]))


@pytest.mark.parametrize("ext", [e for e in FORMATS if e != ".parquet" or HAS_PYARROW])
def test_a_failed_run_keeps_every_complete_row(tmp_path, ext):
    """commit(False), what the master does after an error it caught or a signal: `<stem>.partial<ext>`
    holds every sampled row (also the ones still in the block); the output name stays untouched."""
    (tmp_path / f"out{ext}").write_bytes(b"an earlier complete run")
    rec = Recorder(tmp_path / f"out{ext}", VARIABLES)
    fed = feed(rec, 777)
    assert rec.commit(False) == tmp_path / f"out.partial{ext}"
    back = read_output(tmp_path / f"out.partial{ext}")
    assert np.array_equal(bits(back["time"]), bits([t for t, _ in fed]))
    assert np.array_equal(bits(back["a.x"]), bits([v[2] for _, v in fed]))
    assert (tmp_path / f"out{ext}").read_bytes() == b"an earlier complete run"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([f"out{ext}", f"out.partial{ext}"])


@pytest.mark.parametrize("ext", [e for e in FORMATS if e != ".parquet" or HAS_PYARROW])
def test_a_failed_run_without_rows_leaves_nothing(tmp_path, ext):
    rec = Recorder(tmp_path / f"out{ext}", VARIABLES)
    rec.attach(StandInExecution(SPEC))
    assert rec.commit(False) is None and list(tmp_path.iterdir()) == []


def test_a_killed_process_leaves_the_flushed_csv_rows(tmp_path):
    """A process killed outright (no commit) leaves `<stem>.partial.<random>.csv` with every row
    flushed before; the recorder flushes at least every `flush_seconds` (here every row)."""
    root = Path(__file__).resolve().parents[2]
    script = textwrap.dedent(f"""
        import os, sys
        sys.path.insert(0, {str(root / "tests" / "master")!r})
        from pathlib import Path
        from harness.recorder import Recorder
        from test_recorder import VARIABLES, feed
        rec = Recorder(Path({str(tmp_path)!r}) / "k.csv", VARIABLES, flush_seconds=0.0)
        feed(rec, 40)
        os._exit(9)
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 9, proc.stderr
    (left,) = tmp_path.glob("k.partial.*.csv")
    lines = left.read_text().splitlines()
    assert len(lines) == 41 and all(len(line.split(",")) == 6 for line in lines)
    assert [float(line.split(",")[0]) for line in lines[1:]] == [k * 1e-4 for k in range(40)]


def test_unknown_extension_names_the_supported_ones(tmp_path):
    for name in ("out.xlsx", "out"):
        with pytest.raises(HarnessError) as err:
            Recorder(tmp_path / name, VARIABLES)
        assert "unknown output format" in str(err.value) and ".csv, .parquet" in str(err.value)
        assert err.value.file == "--output"


def test_missing_extra_is_one_line_naming_extension_and_extra_before_the_run(tmp_path, monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "pyarrow" else real(name, *a))
    with pytest.raises(HarnessError) as err:
        output_format(tmp_path / "x.parquet")
    message = str(err.value)
    assert message == (f"--output: {tmp_path / 'x.parquet'}: "
                       "the .parquet output needs pyarrow: pip install 'stewart-cosim[parquet]'")
    from harness.run import RunOptions, run_scenario

    # checked before the archive is even opened (this one does not exist)
    with pytest.raises(HarnessError, match=r"\.parquet output needs pyarrow"):
        run_scenario(tmp_path / "missing.ssp", RunOptions(output=tmp_path / "x.parquet", progress=False))
    assert not any(tmp_path.iterdir())


BUILD = Path(__file__).resolve().parents[2] / "build" / "ssp" / "step_rate.ssp"


@needs_pyarrow
@pytest.mark.fmu
@pytest.mark.skipif(not BUILD.is_file(), reason="needs build/ssp/step_rate.ssp (make build)")
def test_a_scenario_recorded_to_parquet_holds_the_csv_values(tmp_path):
    from harness.run import RunOptions, run_scenario

    results = {ext: run_scenario(BUILD, RunOptions(output=tmp_path / f"s{ext}", stop_time=0.05,
                                                   progress=False))
               for ext in (".csv", ".parquet")}
    csv, parquet = read_output(tmp_path / "s.csv"), read_output(tmp_path / "s.parquet")
    assert list(csv) == list(parquet) == results[".csv"].columns and len(csv["time"]) > 10
    for name in csv:
        assert np.array_equal(bits(csv[name]), bits(parquet[name])), name
    assert results[".parquet"].metrics == results[".csv"].metrics


@pytest.mark.parametrize("every", [1, 3])
def test_the_kept_samples_are_the_rows_of_the_file(tmp_path, every):
    """`keep`: the run's metrics and plot read the recorder's own samples, bit for bit the file's."""
    rec = Recorder(tmp_path / "out.csv", VARIABLES, every=every, keep=["a.v", "b.f"])
    fed = feed(rec, 1300, every=every)
    rec.commit(True)
    kept = rec.samples()
    assert list(kept) == ["time", "b.f", "a.v"]
    back = read_output(tmp_path / "out.csv")
    for name in kept:
        assert np.array_equal(bits(kept[name]), bits(back[name]))
    assert np.array_equal(bits(kept["time"]), bits([t for t, _v in fed]))
    everything = Recorder(tmp_path / "all.csv", VARIABLES, keep=lambda column: True)
    feed(everything, 5)
    everything.commit(True)
    assert list(everything.samples()) == everything.columns
    assert Recorder(tmp_path / "none.csv", VARIABLES).samples() == {}
