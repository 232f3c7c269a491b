"""Sweep summaries (text) and heat maps (PNG) of one metric over two swept dimensions."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from harness.sweep.store import to_number

METRIC_UNITS = {"rise_time": "s", "settling_time": "s", "overshoot": "", "steady_state_error": "",
                "wall_time_s": "s"}


def summary(rows: Sequence[dict[str, str]], metric: str, label_columns: Sequence[str] = ()) -> str:
    """Counts, the metric's range over the ok variants, the best variant and the first errors."""
    ok = [r for r in rows if r.get("status") == "ok"]
    bad = [r for r in rows if r.get("status") != "ok"]
    lines = [f"{len(rows)} variants: {len(ok)} ok, {len(bad)} failed"]
    values = [(to_number(r.get(metric, "")), r) for r in ok]
    finite = [(v, r) for v, r in values if math.isfinite(v)]
    if finite:
        arr = np.array([v for v, _ in finite])
        unit = METRIC_UNITS.get(metric, "")
        lines.append(f"{metric}: min {arr.min():.6g}, median {np.median(arr):.6g}, max {arr.max():.6g} {unit}"
                     + (f" ({len(values) - len(finite)} ok variants without a value)"
                        if len(finite) < len(values) else ""))
        v, best = min(finite, key=lambda p: p[0])
        lines.append(f"best {metric} {v:.6g} {unit}: {describe(best, label_columns)}")
    elif ok:
        lines.append(f"{metric}: no finite value among the ok variants")
    walls = [to_number(r.get("wall_time_s", "")) for r in rows]
    walls = [w for w in walls if math.isfinite(w)]
    if walls:
        lines.append(f"variant wall time: mean {np.mean(walls):.3g} s, total {np.sum(walls):.3g} s")
    for r in bad[:5]:
        lines.append(f"failed {describe(r, label_columns)}: {r.get('error', '')}")
    if len(bad) > 5:
        lines.append(f"... and {len(bad) - 5} more failed variants (see the error column)")
    return "\n".join(lines)


def describe(row: dict[str, str], columns: Sequence[str]) -> str:
    parts = [f"{c}={row.get(c, '')}" for c in columns if row.get(c, "") != ""]
    return f"[{row.get('key', '')}] " + ", ".join(parts)


def heat_map(
    rows: Sequence[dict[str, str]],
    x: str,
    y: str,
    metric: str,
    path: Path,
    x_order: Sequence[str] | None = None,
    y_order: Sequence[str] | None = None,
    title: str = "",
) -> Path:
    """PNG heat map of `metric` over the distinct values of columns `x` and `y` (failed cells grey)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xs = [_norm(v) for v in (x_order or _distinct([r.get(x, "") for r in rows]))]
    ys = [_norm(v) for v in (y_order or _distinct([r.get(y, "") for r in rows]))]
    grid = np.full((len(ys), len(xs)), np.nan)
    failed = np.zeros_like(grid, dtype=bool)
    for r in rows:
        try:
            i, j = ys.index(_norm(r.get(y, ""))), xs.index(_norm(r.get(x, "")))
        except ValueError:
            continue
        if r.get("status") == "ok":
            grid[i, j] = to_number(r.get(metric, ""))
        else:
            failed[i, j] = True
    fig, ax = plt.subplots(figsize=(1.2 + 1.1 * max(3, len(xs)), 1.2 + 0.6 * max(3, len(ys))))
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="lightgrey")
    im = ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, aspect="auto", origin="lower")
    unit = METRIC_UNITS.get(metric, "")
    fig.colorbar(im, ax=ax, label=f"{metric}" + (f" ({unit})" if unit else ""))
    ax.set_xticks(range(len(xs)), [_short(v) for v in xs], rotation=30, ha="right")
    ax.set_yticks(range(len(ys)), [_short(v) for v in ys])
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    finite = grid[np.isfinite(grid)]
    mid = (finite.min() + finite.max()) / 2 if finite.size else 0.0
    for i in range(len(ys)):
        for j in range(len(xs)):
            v = grid[i, j]
            text = "failed" if failed[i, j] else ("n/a" if not math.isfinite(v) else f"{v:.3g}")
            ax.text(j, i, text, ha="center", va="center", fontsize=8,
                    color="black" if not math.isfinite(v) or v > mid else "white")
    ax.set_title(title or f"{metric} over {x} x {y}")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def scatter_map(rows: Sequence[dict[str, str]], x: str, y: str, metric: str, path: Path,
                title: str = "") -> Path:
    """PNG scatter of `metric` over two continuous (randomly sampled) parameters; failed points as x."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.get("status") == "ok"]
    bad = [r for r in rows if r.get("status") != "ok"]
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    xs, ys = [to_number(r.get(x, "")) for r in ok], [to_number(r.get(y, "")) for r in ok]
    cs = [to_number(r.get(metric, "")) for r in ok]
    sc = ax.scatter(xs, ys, c=cs, cmap="viridis", plotnonfinite=True)
    if bad:
        ax.scatter([to_number(r.get(x, "")) for r in bad], [to_number(r.get(y, "")) for r in bad],
                   marker="x", color="red", label="failed")
        ax.legend()
    unit = METRIC_UNITS.get(metric, "")
    fig.colorbar(sc, ax=ax, label=f"{metric}" + (f" ({unit})" if unit else ""))
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(title or f"{metric} over {x} x {y}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _distinct(values: Sequence[str]) -> list[str]:
    out = list(dict.fromkeys(values))
    try:
        return sorted(out, key=float)
    except ValueError:
        return out


def _norm(text: str) -> str:
    """Cell values and axis labels compare as numbers where they are numbers ("10" == "10.0")."""
    try:
        return f"{float(text):.12g}"
    except ValueError:
        return text


def _short(text: str) -> str:
    try:
        return f"{float(text):.4g}"
    except ValueError:
        return text
