"""harness sweep on a 2-worker LocalCluster: results rows, a failing variant, interrupt and resume.

Expected metric values come from the closed-form step response of the toy servo
(y'' = wn^2 (u - y) - 2 zeta wn y', not the sweep's own earlier output).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest
from sweep_support import write_spec

from harness.coupling import DEFAULT_COUPLING
from harness.master import DEFAULT_FEEDTHROUGH
from harness.sweep import run_sweep
from harness.sweep.spec import canonical, variant_key

GRID = """
[sweep]
name = "toy"
stop_time = 0.6
[grid]
"platform.wn" = [30.0, 60.0]
"platform.zeta" = [0.6, 1.2]
"""


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


def _overshoot(zeta: float) -> float:
    return math.exp(-zeta * math.pi / math.sqrt(1 - zeta * zeta)) if zeta < 1 else 0.0


def test_grid_sweep_on_two_workers(tmp_path: Path, toy_ssp: Path, scheduler: str) -> None:
    spec = write_spec(tmp_path, GRID)
    res = run_sweep(toy_ssp, spec, tmp_path / "out", scheduler=scheduler, progress=False, save_traces=True)
    assert (res.n_variants, res.n_run, res.n_ok, res.n_failed) == (4, 4, 4, 0)
    rows = _rows(res.table)
    assert len(rows) == 4
    assert {(float(r["platform.wn"]), float(r["platform.zeta"])) for r in rows} == {
        (30.0, 0.6), (30.0, 1.2), (60.0, 0.6), (60.0, 1.2)}
    workers = {r["worker"] for r in rows}
    assert len(workers) == 2, "both workers ran variants"
    for r in rows:
        wn, zeta = float(r["platform.wn"]), float(r["platform.zeta"])
        assert r["status"] == "ok" and r["axis"] == "y"
        expected = canonical("toy", {"platform.wn": wn, "platform.zeta": zeta}, 0.6, 1e-3,
                             {"algorithm": "gauss-seidel", "coupling": DEFAULT_COUPLING,
                              "feedthrough": DEFAULT_FEEDTHROUGH})
        assert (r["algorithm"], r["coupling"], r["feedthrough"]) == (
            "gauss-seidel", DEFAULT_COUPLING, DEFAULT_FEEDTHROUGH)
        assert r["key"] == variant_key(expected)
        # overshoot of a 2nd-order system, exact up to the sampling of the peak and the O(h^2) midpoint
        # rule (at 0.6 s the response is within 1e-4 of its final value, so measuring the overshoot
        # against the commanded or the reached final value makes no difference)
        assert float(r["overshoot"]) == pytest.approx(_overshoot(zeta), abs=5e-3)
        assert float(r["wall_time_s"]) > 0
        assert (tmp_path / "out" / "traces" / f"toy_{r['key']}.csv").is_file()
    # the archive was unpacked once per worker, not once per task
    assert sum(float(r["prepare_s"]) > 0 for r in rows) <= 2
    # settling time (2 %) of the underdamped wn=60 case: bounded by the envelope estimate 4/(zeta wn)
    r = next(r for r in rows if r["platform.wn"] == "60.0" and r["platform.zeta"] == "0.6")
    assert 0.5 * 4 / (0.6 * 60) < float(r["settling_time"]) < 4 / (0.6 * 60) * 1.2
    assert len(res.heat_maps) == 1 and res.heat_maps[0].stat().st_size > 1000
    assert "4 variants: 4 ok, 0 failed" in res.summary
    trace = _rows(tmp_path / "out" / "traces" / f"toy_{rows[0]['key']}.csv")
    assert len(trace) == 601 and {"time", "setpoint.y", "platform.y"} <= set(trace[0])


def test_failing_variants_are_recorded_and_the_sweep_goes_on(tmp_path: Path, toy_ssp: Path,
                                                              scheduler: str) -> None:
    spec = write_spec(tmp_path, """
[[variant]]
label = "good"
"platform.wn" = 40.0
[[variant]]
label = "fails_mid_run"
"platform.t_fail" = 0.1
[[variant]]
label = "bad_parameter"
"platform.wn" = -5.0
[[variant]]
label = "diverges"
"platform.zeta" = -2.0
[[variant]]
label = "good_after"
"platform.wn" = 50.0
""")
    # read the archive from its path so that the worker that saw fmi2Fatal is restarted
    res = run_sweep(toy_ssp, spec, tmp_path / "out", scheduler=scheduler, progress=False, ship_archive=False)
    rows = {r["variant"]: r for r in _rows(res.table)}
    assert (res.n_ok, res.n_failed) == (2, 3)
    assert rows["good"]["status"] == rows["good_after"]["status"] == "ok"
    assert rows["fails_mid_run"]["status"] == "error"
    assert "t_fail=0.1" in rows["fails_mid_run"]["error"]
    assert float(rows["fails_mid_run"]["end_time"]) == pytest.approx(0.1)
    assert "wn must be positive" in rows["bad_parameter"]["error"]
    assert "diverged" in rows["diverges"]["error"]
    for r in rows.values():
        assert "\n" not in r["error"]


def test_interrupted_sweep_resumes_with_the_missing_variants(tmp_path: Path, toy_ssp: Path, scheduler: str,
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    import harness.sweep as sweep

    spec = write_spec(tmp_path, GRID)
    out = tmp_path / "out"
    real = sweep._finish_row
    calls = []

    def finish_then_interrupt(*args, **kwargs):
        row = real(*args, **kwargs)
        calls.append(row["key"])
        if len(calls) == 2:
            raise KeyboardInterrupt
        return row

    monkeypatch.setattr(sweep, "_finish_row", finish_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(toy_ssp, spec, out, scheduler=scheduler, progress=False)
    monkeypatch.setattr(sweep, "_finish_row", real)
    first = _rows(out / "results.csv")
    assert [r["key"] for r in first] == calls
    # a kill in the middle of a write leaves a torn line: it is dropped, not read as a result
    with open(out / "results.csv", "a", encoding="utf-8") as f:
        f.write("deadbeefdeadbeef,toy,60.0,")
    res = run_sweep(toy_ssp, spec, out, scheduler=scheduler, progress=False)
    assert (res.n_variants, res.n_skipped, res.n_run) == (4, 2, 2)
    rows = _rows(res.table)
    assert len(rows) == 4 and len({r["key"] for r in rows}) == 4
    assert rows[:2] == first, "stored rows are kept as they were"
    # a third run has nothing left to do
    res = run_sweep(toy_ssp, spec, out, scheduler=scheduler, progress=False)
    assert (res.n_skipped, res.n_run) == (4, 0)


def test_serial_random_sweep_is_reproducible(tmp_path: Path, toy_ssp: Path) -> None:
    spec = write_spec(tmp_path, """
[sweep]
stop_time = 0.2
[random]
samples = 3
seed = 7
"platform.wn" = [20, 80]
"platform.substeps" = [1, 3]
""")
    a = run_sweep(toy_ssp, spec, tmp_path / "a", workers=0, progress=False)
    b = run_sweep(toy_ssp, spec, tmp_path / "b", workers=0, progress=False)
    ka, kb = [r["key"] for r in _rows(a.table)], [r["key"] for r in _rows(b.table)]
    assert ka == kb and len(set(ka)) == 3
    for r in _rows(a.table):
        assert 20.0 <= float(r["platform.wn"]) <= 80.0 and r["platform.substeps"] in ("1", "2", "3")
        assert not float(r["platform.wn"]).is_integer(), "a Real with integer bounds is drawn uniformly"
