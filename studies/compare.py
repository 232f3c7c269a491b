"""`harness compare`: run several scenarios on the same move; a figure like the paper's Figs. 5-10
(x, y, z against time, one column per scheme) and a table of the step-response metrics."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmus.common.vocabulary import DESIRED, DESIRED_POSE, PLATFORM, POSE, POSE_UNITS, SETPOINT, column
from harness.metrics import PoseStepMetrics
from harness.plot import DASHED, Line, Panel, draw_panel, pyplot, save_figure
from harness.results import read_csv
from harness.run import RunOptions, run_scenario

#: What each comparison run records: the platform pose and the setpoint (small CSVs).
RECORDED = (*(column(PLATFORM, a) for a in POSE), *(column(SETPOINT, d) for d in DESIRED))
TABLE_COLUMNS = ("scenario", "settling_time_s", "rise_time_s", "overshoot_pct", "steady_state_error_m",
                 "peak_dev_x_m", "peak_dev_y_m", "int_dev_x_m_s", "int_dev_y_m_s", "wall_time_s",
                 "real_time_factor", "settling_time_5pct_s", "time_to_98pct_s")


@dataclass(frozen=True)
class SchemeResult:
    """One scenario's run: its name, trajectory CSV and metrics."""

    name: str
    csv: Path
    metrics: PoseStepMetrics | None
    wall_time: float
    real_time_factor: float

    def row(self) -> dict[str, object]:
        m = self.metrics
        if m is None:
            return {"scenario": self.name}
        return {
            "scenario": self.name,
            "settling_time_s": m.step.settling_time,
            "rise_time_s": m.step.rise_time,
            "overshoot_pct": 100 * m.step.overshoot,
            "steady_state_error_m": m.step.steady_state_error,
            "peak_dev_x_m": m.other_peak_deviation.get("x", math.nan),
            "peak_dev_y_m": m.other_peak_deviation.get("y", math.nan),
            "int_dev_x_m_s": m.other_integral_deviation.get("x", math.nan),
            "int_dev_y_m_s": m.other_integral_deviation.get("y", math.nan),
            "wall_time_s": self.wall_time,
            "real_time_factor": self.real_time_factor,
            "settling_time_5pct_s": m.step.settling_time_5,
            "time_to_98pct_s": m.step.time_to_98,
        }


def scenario_name(path: Path) -> str:
    return path.name.removesuffix(".ssp")


def compare(
    archives: Sequence[Path],
    out_dir: Path,
    step: float | None = None,
    algorithm: str = "gauss-seidel",
    interval: float | None = None,
    sets: Sequence[str] = (),
    progress: bool = True,
    stop_time: float | None = None,
) -> list[SchemeResult]:
    """Run every archive, write `<scenario>.csv`, `comparison.csv` and `comparison.png` into out_dir.
    With `stop_time` every scenario runs to that time and the figure shares one time axis. One
    writer of out_dir at a time (`harness.folder_lock`): another is refused in one line."""
    from harness.folder_lock import folder_lock

    with folder_lock(out_dir, "harness compare"):
        return _compare(archives, out_dir, step, algorithm, interval, sets, progress, stop_time)


def _compare(archives: Sequence[Path], out_dir: Path, step: float | None, algorithm: str,
             interval: float | None, sets: Sequence[str], progress: bool,
             stop_time: float | None) -> list[SchemeResult]:
    results = []
    for archive in archives:
        name = scenario_name(Path(archive))
        result = run_scenario(
            archive,
            RunOptions(step=step, algorithm=algorithm, output=out_dir / f"{name}.csv", interval=interval,
                       variables=RECORDED, sets=sets, progress=progress, stop_time=stop_time),
        )
        results.append(SchemeResult(name, result.output, result.metrics, result.wall_time,
                                    result.real_time_factor))
    write_table(results, out_dir / "comparison.csv")
    plot_comparison(results, out_dir / "comparison.png", share_time=stop_time is not None)
    return results


def write_table(results: Sequence[SchemeResult], path: Path) -> Path:
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=TABLE_COLUMNS)
        writer.writeheader()
        for r in results:
            writer.writerow(r.row())
    return path


def format_table(results: Sequence[SchemeResult]) -> str:
    """The metrics as a Markdown table (times in s, deviations in um, integral deviations over the
    first 0.3 s after the step in um.s)."""
    lines = [
        "| scenario | settling (2%) s | rise (10-90%) s | overshoot % | steady-state error um "
        "| peak x um | peak y um | int. x um.s | int. y um.s | real-time factor |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        row = r.row()
        if r.metrics is None:
            lines.append(f"| {r.name} | - | - | - | - | - | - | - | - | - |")
            continue
        lines.append(
            f"| {r.name} | {row['settling_time_s']:.4g} | {row['rise_time_s']:.4g} | "
            f"{row['overshoot_pct']:.3g} | {1e6 * row['steady_state_error_m']:.3g} | "
            f"{1e6 * row['peak_dev_x_m']:.3g} | {1e6 * row['peak_dev_y_m']:.3g} | "
            f"{1e6 * row['int_dev_x_m_s']:.3g} | {1e6 * row['int_dev_y_m_s']:.3g} | "
            f"{row['real_time_factor']:.3g} |"
        )
    return "\n".join(lines) + "\n"


def comparison_panels(data: Sequence[str]) -> list[Panel]:
    """x and y as deviations from their initial value and z against its setpoint (one column of
    the comparison figure), from the recorded columns."""
    x, y, z = (column(PLATFORM, a) for a in POSE[:3])
    z_d = column(SETPOINT, DESIRED_POSE[2])
    panels = [Panel(f"{a}", f"{a} - {a}(0)", POSE_UNITS[j], [Line(c, None, deviation=True)])
              for j, (a, c) in enumerate(((POSE[0], x), (POSE[1], y)))]
    zp = Panel(POSE[2], POSE[2], POSE_UNITS[2], [Line(z, "response")], by_range=True)
    if z_d in data:
        zp.lines.append(Line(z_d, "setpoint", DASHED))
    return [*panels, zp]


def plot_comparison(results: Sequence[SchemeResult], path: Path, share_time: bool = False) -> Path:
    """x and y (from their initial value) and z against time, one column per scenario (`share_time`:
    one time axis for all columns); drawn by harness.plot (units scaled and stated per panel)."""
    plt = pyplot()
    fig, axes = plt.subplots(3, len(results), figsize=(4.2 * len(results), 7.5),
                             sharex="all" if share_time else "col", squeeze=False)
    for col, r in enumerate(results):
        data = {k: np.asarray(v) for k, v in read_csv(r.csv).items()}
        for row, panel in enumerate(comparison_panels(list(data))):
            draw_panel(axes[row][col], data["time"], data, panel)
            axes[row][col].set_title(r.name if row == 0 else "", fontsize=9)
        axes[-1][col].set_xlabel("time (s)")
    fig.tight_layout()
    return save_figure(fig, path)
