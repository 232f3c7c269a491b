"""PNG plots of a recorder CSV file (matplotlib, Agg backend)."""

from __future__ import annotations

import os
from pathlib import Path

from harness.errors import HarnessError
from harness.metrics import PoseStepMetrics
from harness.recorder import read_output

MAX_PANELS = 8
#: Formats the Agg canvas writes (checked before a run, so a bad --plot fails before simulating).
FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp", "raw", "rgba")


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


def plot_csv(csv: Path, png: Path, metrics: PoseStepMetrics | None = None) -> Path:
    """One panel per component (its recorded columns against time); the commanded axis first."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = read_output(csv)
    t = cols.pop("time")
    groups: dict[str, list[str]] = {}
    for name in cols:
        groups.setdefault(name.split(".", 1)[0], []).append(name)
    panels: list[tuple[str, list[str]]] = []
    if metrics is not None:
        ax = metrics.axis
        panels.append(
            (f"commanded axis {ax}", [c for c in (f"platform.{ax}", f"setpoint.{ax}") if c in cols])
        )
    panels += list(groups.items())[: MAX_PANELS - len(panels)]
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 2.2 * len(panels) + 0.6), sharex=True, squeeze=False)
    for axis, (title, names) in zip(axes[:, 0], panels, strict=True):
        for name in names[:12]:
            axis.plot(t, cols[name], label=name)
        axis.set_title(title, fontsize=9)
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=7, loc="best", ncol=2)
    axes[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    try:
        png.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(png, dpi=110)
    except (OSError, ValueError) as err:
        raise HarnessError(f"cannot write the figure: {getattr(err, 'strerror', None) or err}", "--plot",
                           str(png)) from None
    finally:
        plt.close(fig)
    return png
