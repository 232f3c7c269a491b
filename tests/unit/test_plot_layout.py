"""harness.plot: the panel layout chosen from recorded columns and units, the unit scaling, and a
figure written from a CSV. The columns here are written out by hand (what a run of the force scheme
records), independently of the vocabulary the layout reads."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from harness.plot import GENERIC, plot_csv, unit_scale
from harness.plugins.stewart_plot import LAYOUT, choose_panels, commanded_axis, vocabulary_units

POSE_UNITS = {"x": "m", "y": "m", "z": "m", "alpha": "rad", "beta": "rad", "gamma": "rad"}


def force_scheme_columns() -> dict[str, str | None]:
    """column -> unit, as `harness run` records the step_force_ff scenario (a subset)."""
    cols: dict[str, str | None] = {"time": "s"}
    for a, u in POSE_UNITS.items():
        cols[f"setpoint.{a}_d"] = u
    for a, u in POSE_UNITS.items():
        cols[f"platform.{a}"] = u
    for k in range(1, 7):
        cols[f"platform.F_hold[{k}]"] = "N"
        cols[f"controller.xs[{k}]"] = "m"
        cols[f"controller.F_des[{k}]"] = "N"
        for var, u in (("F", "N"), ("p1", "Pa"), ("p2", "Pa"), ("xs", "m"), ("Q1", "m3/s")):
            cols[f"actuator{k}.{var}"] = u
    cols["controller.cond_H"] = "1"
    return cols


def titles(panels) -> list[str]:
    return [p.title for p in panels]


def test_panels_one_unit_each_commanded_axis_first() -> None:
    cols = force_scheme_columns()
    panels = choose_panels(list(cols), cols, axis="z")
    assert titles(panels)[:5] == [
        "commanded axis z",
        "other positions: deviation from the initial value",
        "other angles: deviation from the initial value",
        "limb forces (F solid, F_des dashed)",
        "chamber pressures (p1 solid, p2 dashed)",
    ]
    for p in panels:
        assert len({cols[ln.column] for ln in p.lines}) == 1, p.title  # one unit per panel
        assert p.unit == cols[p.lines[0].column]
    first = panels[0]
    assert [ln.column for ln in first.lines] == ["platform.z", "setpoint.z_d"]
    assert [ln.column for ln in panels[1].lines] == ["platform.x", "platform.y"]
    assert all(ln.deviation for ln in panels[1].lines + panels[2].lines)
    drawn = {ln.column for p in panels for ln in p.lines}
    # constant setpoints of the other axes and the holding forces are left out
    assert "setpoint.x_d" not in drawn and not any("F_hold" in c for c in drawn)


def test_limb_legends_name_each_limb_once() -> None:
    cols = force_scheme_columns()
    panels = {p.title: p for p in choose_panels(list(cols), cols, axis="z")}
    pressures = panels["chamber pressures (p1 solid, p2 dashed)"]
    assert len(pressures.lines) == 12
    assert [ln.label for ln in pressures.lines if ln.label] == [f"limb {k}" for k in range(1, 7)]
    assert {ln.limb for ln in pressures.lines} == set(range(1, 7))
    spool = panels["spool openings (actuator solid, commanded dashed)"]
    styles = {ln.column: ln.style for ln in spool.lines}
    assert styles["actuator3.xs"] == "-" and styles["controller.xs[3]"] == "--"


def test_without_a_desired_force_the_title_names_no_dashes() -> None:
    cols = {"time": "s", **{f"actuator{k}.F": "N" for k in range(1, 7)}}
    assert titles(choose_panels(list(cols), cols)) == ["limb forces"]


def test_a_quantity_with_two_units_is_split() -> None:
    cols = {"time": "s", "a.F": "N", "b.F": "kN"}
    panels = choose_panels(list(cols), cols)
    assert sorted(p.unit for p in panels) == ["N", "kN"]


def test_rate_scheme_gets_valve_currents_and_no_axis_without_a_step() -> None:
    cols = {"time": "s", **{f"controller.i[{k}]": "A" for k in range(1, 7)}, "platform.z": "m",
            "platform.x": "m"}
    panels = choose_panels(list(cols), cols, axis=None)
    assert titles(panels) == ["positions: deviation from the initial value", "valve currents"]


def test_unit_scale() -> None:
    assert unit_scale("m", 0.002) == (1e3, "mm")
    assert unit_scale("m", 1.5e-5) == pytest.approx((1e6, "um"))
    assert unit_scale("Pa", 1.2e7) == pytest.approx((1e-6, "MPa"))
    assert unit_scale("N", 650.0) == (1.0, "N")
    assert unit_scale("m3/s", 1e-4) == (1.0, "m3/s")  # no prefix before a power
    assert unit_scale(None, 3.0) == (1.0, "")


def test_commanded_axis_is_the_setpoint_that_moves() -> None:
    t = np.linspace(0, 1, 11)
    cols = {"time": t, "setpoint.x_d": np.zeros(11), "setpoint.z_d": np.where(t > 0.5, 1.402, 1.4)}
    assert commanded_axis(cols) == "z"
    assert commanded_axis({"time": t, "setpoint.z_d": np.full(11, 1.4)}) is None


def test_vocabulary_units_of_a_csv_alone() -> None:
    units = vocabulary_units(["platform.z", "setpoint.wx_d", "environment.f_z", "actuator1.p1"])
    assert units == {"platform.z": "m", "setpoint.wx_d": "rad/s", "environment.f_z": "N",
                     "actuator1.p1": None}


def test_plot_csv_writes_a_png(tmp_path: Path) -> None:
    cols = force_scheme_columns()
    t = np.linspace(0.0, 0.2, 41)
    with (tmp_path / "run.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(list(cols))
        for tk in t:
            w.writerow([tk, *(1.4 + (0.002 if (c == "setpoint.z_d" and tk > 0.1) else 0.0) * (c != "time")
                              for c in list(cols)[1:])])
    png = plot_csv(tmp_path / "run.csv", tmp_path / "fig" / "run.png", units=cols, title="run", layout=LAYOUT)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    generic = plot_csv(tmp_path / "run.csv", tmp_path / "fig" / "generic.png", title="run")
    assert generic.read_bytes() != png.read_bytes()


def test_the_generic_layout_draws_one_panel_per_variable_and_unit() -> None:
    cols = {"time": "s", "src.y": "m", "gain.y": "m", "gain.u": "m", "lag.v[1]": "N", "lag.v[2]": "N",
            "lag.y": "1"}
    panels = GENERIC.panels(list(cols), cols, axis="ignored")
    assert [(p.title, p.unit, [ln.column for ln in p.lines]) for p in panels] == [
        ("y", "m", ["src.y", "gain.y"]), ("u", "m", ["gain.u"]), ("v", "N", ["lag.v[1]", "lag.v[2]"]),
        ("y", "1", ["lag.y"]),
    ]
    assert [ln.label for ln in panels[2].lines] == ["[1]", "[2]"]
    assert GENERIC.units(list(cols)) == {c: None for c in cols} and GENERIC.commanded_axis({}) is None
