"""Figures of recorded runs (matplotlib, Agg backend): one panel per quantity, one unit per panel.

A `Layout` chooses the panels from the recorded column names and their units (`panels(columns,
units, axis)`), gives units for a file read without its run (`units(columns)`) and the commanded axis
(`commanded_axis(columns)`). `GENERIC` (here) draws one panel per (variable, unit), the vector
entries `name[k]` of a variable coloured by k; a host plug-in may bring its own (the Stewart
platform's: `harness.plugins.stewart.LAYOUT`, the figures of `harness run --plot`, `harness compare`
and the READMEs). Values are plotted in SI units, scaled by a decimal prefix where it reads better
(mm, um, kN, MPa, mA); the axis label states the unit.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from harness.errors import HarnessError
from harness.results import read_output

if TYPE_CHECKING:
    from harness.plugins import RunMetrics

MAX_PANELS = 8
#: Formats the Agg canvas writes (checked before a run, so a bad --plot fails before simulating).
FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp", "raw", "rgba")
#: decimal prefixes tried for a panel, largest first
PREFIXES = ((1e6, "M"), (1e3, "k"), (1.0, ""), (1e-3, "m"), (1e-6, "u"))
#: units a prefix may precede (not m3/s: "mm3/s" would mean something else)
PREFIXABLE = {"m", "rad", "N", "N.m", "Pa", "A", "m/s", "rad/s"}
SOLID, DASHED = "-", "--"
VECTOR_ENTRY = re.compile(r"^(?P<base>[A-Za-z_]\w*)\[(?P<k>\d+)\]$")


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


def split_column(column: str) -> tuple[str, str, int | None]:
    """(component, base variable, vector index or None): `controller.i[3]` -> (controller, i, 3)."""
    comp, _, var = column.partition(".")
    m = VECTOR_ENTRY.match(var)
    if m:
        return comp, m["base"], int(m["k"])
    return comp, var, None


def one_label_per_limb(lines: list[Line]) -> list[Line]:
    """Keep the legend to one entry per limb (the line styles are stated in the title)."""
    seen: set[str | None] = set()
    out = []
    for ln in lines:
        out.append(ln if ln.label not in seen else Line(ln.column, None, ln.style, ln.limb, ln.deviation))
        seen.add(ln.label)
    return out


class Layout(Protocol):
    """How a family of systems is drawn (see the module docstring)."""

    def panels(self, columns: Sequence[str], units: Mapping[str, str | None],
               axis: str | None = None) -> list[Panel]: ...

    def units(self, columns: Sequence[str]) -> dict[str, str | None]: ...

    def commanded_axis(self, columns: Mapping[str, Sequence[float]]) -> str | None: ...


class GenericLayout:
    """One panel per (variable, unit), in the order recorded, up to `MAX_PANELS`."""

    def panels(self, columns: Sequence[str], units: Mapping[str, str | None],
               axis: str | None = None) -> list[Panel]:
        return rest_panels([c for c in columns if c != "time"], units)[:MAX_PANELS]

    def units(self, columns: Sequence[str]) -> dict[str, str | None]:
        return {c: None for c in columns}

    def commanded_axis(self, columns: Mapping[str, Sequence[float]]) -> str | None:
        return None


def rest_panels(
    columns: Sequence[str],
    units: Mapping[str, str | None],
    split: Callable[[str], tuple[str, str, int | None]] = split_column,
    entry_label: Callable[[int], str] = lambda k: f"[{k}]",
) -> list[Panel]:
    """One panel per (variable, unit) of `columns`; `split(column)` -> (component, variable, index),
    a vector entry labelled `entry_label(index)`, any other line by its component."""
    rest: dict[tuple[str, str | None], list[Line]] = {}
    for c in columns:
        comp, v, k = split(c)
        rest.setdefault((v, units.get(c)), []).append(Line(c, entry_label(k) if k else comp, SOLID, k))
    return [Panel(v, v, u, one_label_per_limb(lines)) for (v, u), lines in rest.items()]


GENERIC = GenericLayout()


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
    metrics: RunMetrics | None = None,
    units: Mapping[str, str | None] | None = None,
    title: str | None = None,
    layout: Layout = GENERIC,
) -> Path:
    """`plot_columns` of a recorded file (CSV or Parquet)."""
    return plot_columns(read_output(csv), png, metrics, units, title, layout)


def plot_columns(
    columns: Mapping[str, np.ndarray],
    png: Path,
    metrics: RunMetrics | None = None,
    units: Mapping[str, str | None] | None = None,
    title: str | None = None,
    layout: Layout = GENERIC,
) -> Path:
    """The panels `layout` picks for recorded columns (`time` first; `units`: the columns' units,
    default the layout's), stacked on one time axis."""
    plt = pyplot()
    data = {k: np.asarray(v, dtype=float) for k, v in columns.items()}
    t = data["time"]
    units = layout.units(list(data)) if units is None else units
    axis = metrics.axis if metrics is not None else layout.commanded_axis(data)
    panels = layout.panels(list(data), units, axis)
    fig, axes = plt.subplots(len(panels) or 1, 1, figsize=(9, 2.1 * max(len(panels), 1) + 0.7),
                             sharex=True, squeeze=False)
    for ax, panel in zip(axes[:, 0], panels, strict=False):
        draw_panel(ax, t, data, panel)
    axes[-1, 0].set_xlabel("time (s)")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.985) if title else None)
    return save_figure(fig, png)
