"""Figures of the workspace study (matplotlib, Agg): workspace slices, linear-map heat maps,
degradation against cond(H), co-simulation against the linear prediction."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fmus.common.schemes import SCHEMES
from fmus.common.vocabulary import PLATFORM, POSE, column
from studies.workspace import reach as ws
from studies.workspace.tables import SLICE_HEIGHTS


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def workspace_slices(path: Path, n: int = 161) -> Path:
    """x-y membership at four heights (zero orientation) and the alpha-beta tilt map at the centre,
    coloured by the first limit a pose violates."""
    plt = _plt()
    fig, axes = plt.subplots(1, 5, figsize=(17, 3.8), constrained_layout=True)
    xy = np.linspace(-0.75, 0.75, n)
    X, Y = np.meshgrid(xy, xy, indexing="ij")
    cmap = plt.matplotlib.colors.ListedColormap(["#2b8cbe", "#fdae61", "#d7191c", "#7b3294"])

    def code(p: np.ndarray) -> np.ndarray:
        r = ws.reach(p)
        return np.select([r.inside, ~r.stroke_ok, ~r.joints_ok], [0, 1, 2], 3).reshape(n, n)

    for ax, z in zip(axes[:4], (1.1, *SLICE_HEIGHTS), strict=True):
        p = np.zeros((n * n, 6))
        p[:, 0], p[:, 1], p[:, 2] = X.ravel(), Y.ravel(), z
        ax.pcolormesh(X, Y, code(p), cmap=cmap, vmin=-0.5, vmax=3.5, shading="auto")
        ax.set(title=f"x-y at z = {z:.2f} m", xlabel="x (m)", ylabel="y (m)", aspect="equal")
    ab = np.linspace(-0.8, 0.8, n)
    A, B = np.meshgrid(ab, ab, indexing="ij")
    p = np.zeros((n * n, 6))
    p[:, 2], p[:, 3], p[:, 4] = 1.4, A.ravel(), B.ravel()
    m = axes[4].pcolormesh(A, B, code(p), cmap=cmap, vmin=-0.5, vmax=3.5, shading="auto")
    axes[4].set(title="tilt at the centre, z = 1.40 m", xlabel="alpha (rad)", ylabel="beta (rad)",
                aspect="equal")
    cb = fig.colorbar(m, ax=axes, ticks=[0, 1, 2, 3], shrink=0.8)
    cb.ax.set_yticklabels(["inside", "stroke", "joint angle", "cond(H)"])
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _grid(table: dict, mask: np.ndarray, a: str, b: str, col: str):
    xa, xb = np.unique(table[a][mask]), np.unique(table[b][mask])
    Z = np.full((len(xa), len(xb)), np.nan)
    ia = np.searchsorted(xa, table[a][mask])
    ib = np.searchsorted(xb, table[b][mask])
    Z[ia, ib] = table[col][mask]
    return xa, xb, Z


def linear_slices(path: Path, table: dict, payload: float = 250.0) -> Path | None:
    """Heat maps of the linear map over the slice grids at one payload: per scheme, gain margin and
    linear settling time of the paper's move at z = 1.40 m, and the gain margin over the tilt map."""
    sets = table.get("set")
    if sets is None or not np.any(sets == "xy_z1.40"):
        return None
    plt = _plt()
    fig, axes = plt.subplots(2, 4, figsize=(17, 7.5), constrained_layout=True)
    panels = (("xy_z1.40", "x", "y", "gain_margin", "gain margin, x-y at z = 1.40 m"),
              ("xy_z1.40", "x", "y", "settling_time", "linear settling (s), z = 1.40 m"),
              ("xy_z1.40", "x", "y", "peak_dev_x", "peak x deviation (m), z = 1.40 m"),
              ("tilt_centre", "alpha", "beta", "gain_margin", "gain margin, tilt at the centre"))
    shared = {"gain_margin", "peak_dev_x"}  # one colour scale for both schemes: compare at a glance
    for row, scheme in enumerate(SCHEMES):
        for ax, (s, a, b, col, title) in zip(axes[row], panels, strict=True):
            mask = (sets == s) & (table["scheme"] == scheme) & (table["payload"] == payload)
            xa, xb, Z = _grid(table, mask, a, b, col)
            both = (sets == s) & (table["payload"] == payload)
            vals = table[col][both]
            lim = (np.nanmin(vals), np.nanmax(vals)) if col in shared else (None, None)
            m = ax.pcolormesh(xa, xb, Z.T, shading="nearest", cmap="viridis", vmin=lim[0], vmax=lim[1])
            fig.colorbar(m, ax=ax)
            ax.set(title=f"{scheme}: {title}", xlabel=a, ylabel=b, aspect="equal")
    fig.suptitle(f"linear map, top member + payload {payload:.0f} kg, tuned gains")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def degradation(path: Path, table: dict) -> Path:
    """Gain margin and linear settling against cond(H), every pose, per scheme and payload."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5), constrained_layout=True)
    for col, scheme in enumerate(SCHEMES):
        for payload in np.unique(table["payload"]):
            mask = (table["scheme"] == scheme) & (table["payload"] == payload)
            for ax, metric in zip(axes[:, col], ("gain_margin", "settling_time"), strict=True):
                ax.scatter(table["cond_H"][mask], table[metric][mask], s=2, alpha=0.4,
                           label=f"{payload:.0f} kg")
                ax.set(title=f"{scheme}: {metric}", xlabel="cond(H) (dimensionless)", ylabel=metric)
        axes[0, col].axhline(1.0, color="k", lw=0.8)
        axes[0, col].legend(markerscale=5)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def cosim_vs_linear(path: Path, rows: list[dict]) -> Path | None:
    """Co-simulated against linear settling time and steady-state error, per scenario."""
    if not rows:
        return None
    plt = _plt()

    def f(r, c):
        try:
            return float(r[c])
        except (TypeError, ValueError, KeyError):
            return np.nan

    fig, axes = plt.subplots(1, 2, figsize=(12, 5), constrained_layout=True)
    for sc in sorted({r["scenario"] for r in rows}):
        sub = [r for r in rows if r["scenario"] == sc]
        axes[0].loglog([f(r, "lin_settling_time") for r in sub], [f(r, "settling_time") for r in sub],
                       ".", label=sc)
        axes[1].plot([1e6 * f(r, "lin_steady_state_error") for r in sub],
                     [1e6 * f(r, "steady_state_error") for r in sub], ".", label=sc)
    lim = axes[0].get_xlim()
    axes[0].plot(lim, lim, "k-", lw=0.8)
    axes[0].set(xlabel="linear settling (s)", ylabel="co-simulated settling (s)",
                title="settling (2 %) of the move")
    axes[1].set(xlabel="linear steady-state error (um)", ylabel="co-simulated (um)",
                title="steady-state error (force: sag; rate: no linear value)")
    for ax in axes:
        ax.legend()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def worst_trajectories(path: Path, traces: list[tuple[dict, Path]]) -> Path | None:
    """z and the x/y deviations over time of the re-run variants (nominal and worst per scenario)."""
    if not traces:
        return None
    from harness.results import read_csv

    plt = _plt()
    scenarios = list(dict.fromkeys(r["scenario"] for r, _ in traces))
    fig, axes = plt.subplots(2, len(scenarios), figsize=(5.5 * len(scenarios), 7), constrained_layout=True,
                             squeeze=False)
    for col, sc in enumerate(scenarios):
        for r, p in ((r, p) for r, p in traces if r["scenario"] == sc):
            c = read_csv(p)
            t = np.asarray(c["time"])
            lab = (f"{r['chosen_as']}: ({float(r['x']):.2f}, {float(r['y']):.2f}, {float(r['z']):.2f}) m, "
                   f"{float(r['payload']):.0f} kg")
            axes[0, col].plot(t, 1e3 * (np.asarray(c[column(PLATFORM, POSE[2])]) - float(r["z"])), label=lab)
            for ax_name, ls in (("x", "-"), ("y", "--")):
                axes[1, col].plot(t, 1e6 * (np.asarray(c[column(PLATFORM, ax_name)]) - float(r[ax_name])), ls,
                                  label=f"{ax_name}, {r['chosen_as']}")
        axes[0, col].set(title=f"{sc}: z - z0 (mm), paper's move", xlabel="t (s)")
        axes[1, col].set(title=f"{sc}: x, y deviation (um)", xlabel="t (s)")
        for ax in axes[:, col]:
            ax.legend(fontsize=7)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def draw_all(out: Path, table: dict, cosim_rows: list[dict],
             traces: list[tuple[dict, Path]] | None = None) -> list[Path]:
    paths = [workspace_slices(out / "workspace_slices.png"),
             linear_slices(out / "linear_slices.png", table),
             degradation(out / "degradation.png", table),
             cosim_vs_linear(out / "cosim_vs_linear.png", cosim_rows),
             worst_trajectories(out / "worst_trajectories.png", traces or [])]
    return [p for p in paths if p is not None]
