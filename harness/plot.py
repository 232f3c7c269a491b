"""Figures of recorded runs (matplotlib, Agg backend): one panel per quantity, one unit per panel.

`choose_panels(columns, units, axis)` is the layout, a pure function of the recorded column names and
their units (the modelDescription units the run knows; `vocabulary_units` for a CSV alone):

1. the commanded axis against its setpoint;
2. the deviations of the other pose axes from their initial value (positions, then angles);
3. the contact force (Environment);
4. limb forces (actuator F solid, controller F_des dashed), chamber pressures (p1 solid, p2 dashed),
   spool openings (actuator xs solid, commanded xs dashed), valve currents;
5. every other recorded quantity, one panel per (variable, unit), up to `MAX_PANELS`.

Per-limb signals are coloured by limb and labelled `limb k`; constant setpoints of the other axes and
the platform's holding forces are left out. Values are plotted in SI units, scaled by a decimal
prefix where it reads better (mm, um, kN, MPa, mA); the axis label states the unit. The same code
draws `harness run --plot`, `harness compare` and the README figures.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fmus.common.vocabulary import (
    ACTUATORS,
    CHAMBER_PRESSURES,
    COMMANDED_WRENCH,
    DESIRED,
    DESIRED_LIMB_FORCE,
    DESIRED_POSE,
    DESIRED_TWIST,
    ENVIRONMENT_WRENCH,
    EXTERNAL_WRENCH,
    HOLDING_FORCE,
    LIMB_FORCE,
    MEASURED_FORCE,
    NORMAL_FORCE,
    POSE,
    POSE_UNITS,
    SPOOL_COMMAND,
    TWIST,
    TWIST_UNITS,
    VALVE_CURRENT,
    WRENCH_UNITS,
)
from harness.errors import HarnessError
from harness.metrics import PoseStepMetrics
from harness.results import read_output

MAX_PANELS = 8
#: Formats the Agg canvas writes (checked before a run, so a bad --plot fails before simulating).
FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp", "raw", "rgba")
#: decimal prefixes tried for a panel, largest first
PREFIXES = ((1e6, "M"), (1e3, "k"), (1.0, ""), (1e-3, "m"), (1e-6, "u"))
#: units a prefix may precede (not m3/s: "mm3/s" would mean something else)
PREFIXABLE = {"m", "rad", "N", "N.m", "Pa", "A", "m/s", "rad/s"}
SOLID, DASHED = "-", "--"
_LIMB = re.compile(r"^(?P<base>[A-Za-z_]\w*)\[(?P<k>\d+)\]$")


# ------------------------------------------------------------------------------ layout
@dataclass(frozen=True)
class Line:
    """One curve: a column, its legend label (None: no legend entry), style and limb (colour)."""

    column: str
    label: str | None
    style: str = SOLID
    limb: int | None = None
    deviation: bool = False  # plot column - column(0)


@dataclass
class Panel:
    """One axes: a quantity with one unit."""

    title: str
    quantity: str  # y-axis label without the unit, e.g. "z" or "limb force"
    unit: str | None
    lines: list[Line] = field(default_factory=list)
    by_range: bool = False  # choose the prefix from the range, not the peak (a move about an offset)


def vocabulary_units(columns: Sequence[str]) -> dict[str, str | None]:
    """Units of the columns the vocabulary knows (pose, twist, wrenches); None for the others.
    For a CSV without its run (the run passes the modelDescription units instead)."""
    known = dict(zip(POSE + DESIRED_POSE, POSE_UNITS * 2, strict=True))
    known.update(zip(TWIST + DESIRED_TWIST, TWIST_UNITS * 2, strict=True))
    for names in (ENVIRONMENT_WRENCH, EXTERNAL_WRENCH, COMMANDED_WRENCH):
        known.update(zip(names, WRENCH_UNITS, strict=True))
    known[NORMAL_FORCE] = "N"
    return {c: known.get(c.split(".", 1)[-1]) for c in columns}


def _split(column: str) -> tuple[str, str, int | None]:
    """(component, base variable, limb number or None): `controller.i[3]` -> (controller, i, 3);
    `actuator3.F` -> (actuator3, F, 3)."""
    comp, _, var = column.partition(".")
    m = _LIMB.match(var)
    if m:
        return comp, m["base"], int(m["k"])
    if comp in ACTUATORS:
        return comp, var, ACTUATORS.index(comp) + 1
    return comp, var, None


def commanded_axis(columns: Mapping[str, Sequence[float]]) -> str | None:
    """The pose axis whose desired value changes during the record (the first one), else None."""
    for axis, desired in zip(POSE, DESIRED_POSE, strict=True):
        for name, values in columns.items():
            if name.endswith(f".{desired}") and len(values) and np.ptp(np.asarray(values, float)) > 0:
                return axis
    return None


#: per-limb quantities, one panel each: (title, quantity, [(variable, style)], what the dashed lines are)
LIMB_PANELS = (
    ("limb forces", "limb force", ((LIMB_FORCE, SOLID), (DESIRED_LIMB_FORCE, DASHED)),
     f"{LIMB_FORCE} solid, {DESIRED_LIMB_FORCE} dashed"),
    ("chamber pressures", "pressure", ((CHAMBER_PRESSURES[0], SOLID), (CHAMBER_PRESSURES[1], DASHED)),
     f"{CHAMBER_PRESSURES[0]} solid, {CHAMBER_PRESSURES[1]} dashed"),
    ("spool openings", "spool", ((SPOOL_COMMAND, SOLID),), "actuator solid, commanded dashed"),
    ("valve currents", "current", ((VALVE_CURRENT, SOLID),), ""),
    ("measured limb forces", "measured limb force", ((MEASURED_FORCE, SOLID),), ""),
)


def choose_panels(
    columns: Sequence[str], units: Mapping[str, str | None], axis: str | None = None
) -> list[Panel]:
    """The figure's panels for the recorded `columns` (`time` ignored) with their `units`; `axis`
    is the commanded pose axis (None: the pose axes are drawn as deviations only)."""
    cols = [c for c in columns if c != "time"]
    split = {c: _split(c) for c in cols}
    used: set[str] = set()
    panels: list[Panel] = []

    def unit(c: str) -> str | None:
        return units.get(c)

    # 1-2: the pose
    pose_cols = {v: c for c, (comp, v, k) in split.items() if v in POSE and k is None}
    desired_cols = {v: c for c, (comp, v, k) in split.items() if v in DESIRED and k is None}
    if axis is not None and axis in pose_cols:
        p = Panel(f"commanded axis {axis}", axis, unit(pose_cols[axis]), [Line(pose_cols[axis], "response")],
                  by_range=True)
        sp = desired_cols.get(DESIRED_POSE[POSE.index(axis)])
        if sp is not None:
            p.lines.append(Line(sp, "setpoint", DASHED))
        panels.append(p)
    for kind in ("m", "rad"):
        names = [a for a in POSE if a in pose_cols and a != axis and unit(pose_cols[a]) == kind]
        if names:
            what = "positions" if kind == "m" else "angles"
            title = f"other {what}" if axis else what
            panels.append(Panel(f"{title}: deviation from the initial value", "deviation", kind,
                                [Line(pose_cols[a], a, deviation=True) for a in names]))
    used.update(pose_cols.values())
    used.update(desired_cols.values())  # the other setpoints are constant lines; the axis's is drawn

    # 3: the contact
    for c, (comp, v, _) in split.items():
        if v == NORMAL_FORCE:
            panels.append(Panel("contact normal force", "normal force", unit(c), [Line(c, comp)]))
            used.add(c)

    # 4: per-limb quantities
    limb_cols = {c: s for c, s in split.items() if s[2] is not None and c not in used}
    used.update(c for c, (_, v, _) in limb_cols.items() if v == HOLDING_FORCE)  # constants
    for title, quantity, members, styles in LIMB_PANELS:
        lines = []
        for var, style in members:
            for c, (comp, v, k) in limb_cols.items():
                if v != var or c in used:
                    continue
                # the controller's xs[k] is the commanded spool opening; the actuator's xs the opening
                st = DASHED if var == SPOOL_COMMAND and comp not in ACTUATORS else style
                lines.append(Line(c, f"limb {k}", st, k))
        if not lines:
            continue
        lines.sort(key=lambda ln: ln.style != SOLID)  # the legend labels the solid lines
        us = {unit(ln.column) for ln in lines}
        for u in sorted(us, key=str):  # one panel per unit, should a quantity mix them
            sel = [ln for ln in lines if unit(ln.column) == u]
            both = len({ln.style for ln in sel}) > 1
            name = f"{title} ({styles})" if both else title
            panels.append(Panel(name, quantity, u, _one_label_per_limb(sel)))
            used.update(ln.column for ln in sel)

    # 5: the rest, one panel per (variable, unit)
    rest: dict[tuple[str, str | None], list[Line]] = {}
    for c in cols:
        if c in used:
            continue
        comp, v, k = split[c]
        rest.setdefault((v, unit(c)), []).append(Line(c, f"limb {k}" if k else comp, SOLID, k))
    for (v, u), lines in rest.items():
        panels.append(Panel(v, v, u, _one_label_per_limb(lines)))
    return panels[:MAX_PANELS]


def _one_label_per_limb(lines: list[Line]) -> list[Line]:
    """Keep the legend to one entry per limb (the line styles are stated in the title)."""
    seen: set[str | None] = set()
    out = []
    for ln in lines:
        out.append(ln if ln.label not in seen else Line(ln.column, None, ln.style, ln.limb, ln.deviation))
        seen.add(ln.label)
    return out


def unit_scale(unit: str | None, peak: float) -> tuple[float, str]:
    """(factor, shown unit): the decimal prefix that puts `peak` (in `unit`) between 1 and 1000."""
    if unit is None:
        return 1.0, ""
    if unit not in PREFIXABLE or not math.isfinite(peak) or peak == 0.0:
        return 1.0, unit
    for factor, prefix in PREFIXES:
        if peak >= factor:
            return 1.0 / factor, prefix + unit
    return 1e6, "u" + unit


# ------------------------------------------------------------------------------ drawing
def limb_colour(k: int | None, j: int) -> str:
    """Limb k's colour (the same in every panel); the j-th colour for a non-limb line."""
    return f"C{(k - 1 if k else j) % 10}"


def draw_panel(ax: object, t: np.ndarray, data: Mapping[str, np.ndarray], panel: Panel) -> None:
    """Draw `panel` into the matplotlib axes `ax`."""
    ys = []
    for ln in panel.lines:
        y = np.asarray(data[ln.column], dtype=float)
        ys.append(y - y[0] if ln.deviation and len(y) else y)
    size = np.ptp if panel.by_range else (lambda y: np.max(np.abs(y)))
    peak = max((float(size(y)) for y in ys if len(y)), default=0.0)
    factor, shown = unit_scale(panel.unit, peak)
    for j, (ln, y) in enumerate(zip(panel.lines, ys, strict=True)):
        ax.plot(t, factor * y, ln.style, color=limb_colour(ln.limb, j), lw=1.0, label=ln.label)
    ax.set_title(panel.title, fontsize=9)
    ax.set_ylabel(f"{panel.quantity} ({shown})" if shown else panel.quantity, fontsize=8)
    ax.grid(True, alpha=0.3)
    if any(ln.label for ln in panel.lines):
        n = sum(1 for ln in panel.lines if ln.label)
        ax.legend(fontsize=7, loc="best", ncol=3 if n > 3 else 1)


def pyplot():  # noqa: ANN201 (matplotlib.pyplot, imported on first use)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: object, png: Path) -> Path:
    """Write the figure; HarnessError naming --plot if that fails."""
    plt = pyplot()
    try:
        png.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(png, dpi=110)
    except (OSError, ValueError) as err:
        raise HarnessError(f"cannot write the figure: {getattr(err, 'strerror', None) or err}", "--plot",
                           str(png)) from None
    finally:
        plt.close(fig)
    return png


def check_plot_path(png: Path) -> None:
    """HarnessError naming --plot if the figure could not be written to `png`."""
    ext = png.suffix.lower().lstrip(".")
    if ext not in FORMATS:
        known = ", .".join(FORMATS)
        what = png.suffix or "(none)"
        raise HarnessError(f"unknown figure format {what!r} (one of .{known})", "--plot", str(png))
    folder = png.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise HarnessError(f"cannot create the folder {folder}: {err.strerror}", "--plot", str(png)) from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise HarnessError(f"cannot write into {folder}", "--plot", str(png))


def plot_csv(
    csv: Path,
    png: Path,
    metrics: PoseStepMetrics | None = None,
    units: Mapping[str, str | None] | None = None,
    title: str | None = None,
) -> Path:
    """`plot_columns` of a recorded file (CSV or Parquet)."""
    return plot_columns(read_output(csv), png, metrics, units, title)


def plot_columns(
    columns: Mapping[str, np.ndarray],
    png: Path,
    metrics: PoseStepMetrics | None = None,
    units: Mapping[str, str | None] | None = None,
    title: str | None = None,
) -> Path:
    """The panels `choose_panels` picks for recorded columns (`time` first; `units`: the columns'
    units, default `vocabulary_units`), stacked on one time axis."""
    plt = pyplot()
    data = {k: np.asarray(v, dtype=float) for k, v in columns.items()}
    t = data["time"]
    units = vocabulary_units(list(data)) if units is None else units
    axis = metrics.axis if metrics is not None else commanded_axis(data)
    panels = choose_panels(list(data), units, axis)
    fig, axes = plt.subplots(len(panels) or 1, 1, figsize=(9, 2.1 * max(len(panels), 1) + 0.7),
                             sharex=True, squeeze=False)
    for ax, panel in zip(axes[:, 0], panels, strict=False):
        draw_panel(ax, t, data, panel)
    axes[-1, 0].set_xlabel("time (s)")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.985) if title else None)
    return save_figure(fig, png)
