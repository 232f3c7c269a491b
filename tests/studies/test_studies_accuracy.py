"""The bookkeeping of the accuracy study (studies.accuracy) on synthetic rows (no FMUs)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from studies.accuracy import AccuracyRow, format_table, largest_step_within, plot, write_csv


def _row(scenario: str, alg: str, h: float, ez: float) -> AccuracyRow:
    status = "ok" if math.isfinite(ez) else "failed"
    return AccuracyRow(scenario, alg, h, 0.4, ez / 10, ez / 10, ez, 1.0, status)


ROWS = [
    _row("s", "gauss-seidel", 1e-4, 5e-6),
    _row("s", "gauss-seidel", 2e-4, 10e-6),
    _row("s", "gauss-seidel", 5e-4, 25e-6),
    _row("s", "jacobi", 1e-4, 15e-6),
    _row("s", "jacobi", 2e-4, math.inf),  # unstable
    _row("s", "jacobi", 5e-4, 19e-6),  # under the tolerance again, but a smaller step failed
    _row("t", "jacobi", 1e-4, 30e-6),
]


def test_largest_step_requires_every_smaller_step_to_pass():
    best = largest_step_within(ROWS, 20e-6)
    assert best[("s", "gauss-seidel")] == 2e-4
    assert best[("s", "jacobi")] == 1e-4
    assert math.isnan(best[("t", "jacobi")])


def test_table_csv_and_plot(tmp_path: Path):
    text = format_table(ROWS)
    assert "fail" in text and "2e-04" in text and "none" in text
    path = write_csv(ROWS, tmp_path / "a.csv")
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(ROWS) and float(rows[1]["max_err_z_m"]) == 10e-6
    assert plot(ROWS, tmp_path / "a.png").stat().st_size > 1000


def test_the_coupling_is_a_dimension_of_the_verdict_and_the_table(tmp_path: Path):
    rows = [
        AccuracyRow("s", "jacobi", 1e-4, 0.4, 0.0, 0.0, 15e-6, 2.0, "ok", "zoh"),
        AccuracyRow("s", "jacobi", 2e-4, 0.4, 0.0, 0.0, 32e-6, 1.0, "ok", "zoh"),
        AccuracyRow("s", "jacobi", 1e-4, 0.4, 0.0, 0.0, 1e-6, 2.1, "ok", "midpoint"),
        AccuracyRow("s", "jacobi", 2e-4, 0.4, 0.0, 0.0, 4e-6, 1.1, "ok", "midpoint"),
    ]
    best = largest_step_within(rows, 20e-6)
    assert best == {("s", "jacobi", "zoh"): 1e-4, ("s", "jacobi", "midpoint"): 2e-4}
    text = format_table(rows)
    assert "midpoint" in text and "0.0002 s (4 um, 1.1 s wall)" in text
    with open(write_csv(rows, tmp_path / "a.csv"), newline="") as fh:
        assert [r["coupling"] for r in csv.DictReader(fh)] == ["zoh", "zoh", "midpoint", "midpoint"]


def test_the_feedthrough_mode_is_a_dimension_too(tmp_path: Path):
    rows = [
        AccuracyRow("s", "jacobi", 1e-4, 0.4, 0.0, 0.0, 11e-6, 2.0, "ok", "midpoint", "off"),
        AccuracyRow("s", "jacobi", 2e-4, 0.4, 0.0, 0.0, 23e-6, 1.0, "ok", "midpoint", "off"),
        AccuracyRow("s", "jacobi", 1e-4, 0.4, 0.0, 0.0, 0.6e-6, 2.1, "ok", "midpoint"),
        AccuracyRow("s", "jacobi", 2e-4, 0.4, 0.0, 0.0, 2e-6, 1.1, "ok", "midpoint"),
    ]
    best = largest_step_within(rows, 20e-6)
    assert best == {("s", "jacobi", "midpoint, feed-through off"): 1e-4, ("s", "jacobi", "midpoint"): 2e-4}
    with open(write_csv(rows, tmp_path / "a.csv"), newline="") as fh:
        assert [r["feedthrough"] for r in csv.DictReader(fh)] == ["off", "off", "resolve", "resolve"]
