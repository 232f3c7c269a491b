"""The study's numbers in Markdown (DIR/summary.md): the workspace, the linear map per scheme and
payload (nominal, median, worst and where, centre against edge), the co-simulated sample (failures,
agreement with the linear prediction), sizes and wall times.

    python -m studies.workspace.summary DIR      # re-reads DIR's CSVs and study.json
"""

from __future__ import annotations

import json
import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from fmus.common.schemes import SCHEMES
from studies.workspace.reach import POSE_NAMES
from studies.workspace.tables import columns_of, read_csv_rows

NOMINAL = (0.0, 0.0, 1.4, 0.0, 0.0, 0.0)
#: half-ranges of the workspace per axis (its extent from the nominal pose, m and rad), for the
#: normalised distance that separates the centre from the edge
HALF_RANGE = np.array([0.65, 0.65, 0.4, 0.6, 0.6, 1.2])


def _pose(t: dict, i: int) -> str:
    return "(" + ", ".join(f"{t[n][i]:.2f}" for n in POSE_NAMES) + f") {t['payload'][i]:.0f} kg"


def _median(v: np.ndarray, mask: np.ndarray, scale: float) -> str:
    return f"{scale * np.median(v[mask]):.4g}" if mask.any() else "-"


def linear_tables(t: dict) -> list[str]:
    d = np.sqrt(sum(((t[n] - NOMINAL[k]) / HALF_RANGE[k]) ** 2 for k, n in enumerate(POSE_NAMES)))
    nominal = np.all([t[n] == NOMINAL[k] for k, n in enumerate(POSE_NAMES)], axis=0)
    out = ["| scheme | payload kg | figure | nominal | median | centre (d < 0.25) median | "
           "edge (d > 0.75) median | worst | worst pose (x, y, z m, alpha, beta, gamma rad) |",
           "|---|---|---|---|---|---|---|---|---|"]
    figs = (("settling_time", "linear settling (s)", 1, 1.0), ("gain_margin", "gain margin", -1, 1.0),
            ("min_damping", "least damping", -1, 1.0), ("peak_dev_x", "peak x, 2 mm z move (um)", 1, 1e6),
            ("peak_dev_y", "peak y, 2 mm z move (um)", 1, 1e6), ("sag_z", "sag z (um)", -1, 1e6),
            ("hold_ratio", "holding force / capacity", 1, 1.0))
    for scheme in SCHEMES:
        for m in np.unique(t["payload"]):
            sel = (t["scheme"] == scheme) & (t["payload"] == m)
            for col, name, sign, scale in figs:
                v = t[col]
                ok = sel & np.isfinite(v)
                if not ok.any():
                    continue
                idx = np.flatnonzero(ok)
                worst = idx[np.argmax(sign * v[idx])]
                nom = np.flatnonzero(sel & nominal)
                cells = [f"{scale * v[nom[0]]:.4g}" if len(nom) else "-"]
                cells += [_median(v, mask, scale) for mask in (ok, ok & (d < 0.25), ok & (d > 0.75))]
                out.append(f"| {scheme} | {m:.0f} | {name} | {' | '.join(cells)} | {scale * v[worst]:.4g} | "
                           f"{_pose(t, worst)} |")
    return out


def stability(t: dict) -> list[str]:
    out = ["| scheme | payload kg | poses | linearly unstable | gain margin < 2 (6 dB lost) | "
           "spool saturates on the paper's move |", "|---|---|---|---|---|---|"]
    for scheme in SCHEMES:
        for m in np.unique(t["payload"]):
            sel = (t["scheme"] == scheme) & (t["payload"] == m)
            n = int(sel.sum())
            gm, sp = t["gain_margin"][sel], t["spool_peak_ratio"][sel]
            out.append(f"| {scheme} | {m:.0f} | {n} | {np.mean(gm < 1):.1%} | {np.mean(gm < 2):.1%} | "
                       f"{np.mean(sp > 1):.1%} |")
    return out


def _f(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def cosim_tables(rows: list[dict]) -> list[str]:
    out = ["| scenario | rows | ok runs | settled | failure classes (a row may have several) | "
           "settling: median abs(cosim/linear - 1), linear rows | peak x cosim / linear (median) |",
           "|---|---|---|---|---|---|---|"]
    for sc in ("step_rate", "step_force", "step_force_ff"):
        sub = [r for r in rows if r["scenario"] == sc]
        if not sub:
            continue
        classes = Counter(c for r in sub for c in r["failure"].split(";") if c)
        linear = [r for r in sub if "spool_saturation" not in r["failure"]
                  and "linearly_unstable" not in r["failure"] and math.isfinite(_f(r["settling_rel_diff"]))]
        rel = np.median([abs(_f(r["settling_rel_diff"])) for r in linear]) if linear else math.nan
        px = [(_f(r["peak_dev_x"]) / _f(r["lin_peak_dev_x"])) for r in sub
              if r["move_axis"] == "z" and _f(r.get("lin_peak_dev_x")) > 0]
        out.append(f"| {sc} | {len(sub)} | {sum(r['status'] == 'ok' for r in sub)} | "
                   f"{sum(math.isfinite(_f(r['settling_time'])) for r in sub)} | "
                   f"{', '.join(f'{k} {v}' for k, v in classes.most_common()) or '-'} | "
                   f"{rel:.3f} ({len(linear)} rows) | {np.median(px) if px else math.nan:.3g} |")
    return out


def write(out: Path) -> Path:
    t = columns_of(read_csv_rows(out / "linear_map.csv"))
    rec = json.loads((out / "study.json").read_text()) if (out / "study.json").is_file() else {}
    lines = ["# Workspace study: summary", ""]
    if rec:
        v6, vp = rec["volume"]["6d"], rec["volume"]["position"]
        lines += [f"Workspace volume: {v6['value']:.4g} +- {v6['std_error']:.2g} {v6['unit']} (6-D), "
                  f"position at zero orientation {vp['value']:.4g} +- {vp['std_error']:.2g} {vp['unit']} "
                  f"({v6['samples']} Monte-Carlo samples each; samples rejected by stroke "
                  f"{v6['rejected_by']['stroke']:.1%}, joints {v6['rejected_by']['joints']:.1%}, "
                  f"conditioning {v6['rejected_by']['conditioning']:.1%} in 6-D).", ""]
    lines += ["## Linear map", "", *linear_tables(t), "", *stability(t), ""]
    if (out / "cosim.csv").is_file():
        lines += ["## Co-simulated sample", "", *cosim_tables(read_csv_rows(out / "cosim.csv")), ""]
    if rec:
        lines += ["## Size and time", "", "```", json.dumps({k: rec[k] for k in rec if k != "figures"},
                                                             indent=1, default=float), "```", ""]
    path = out / "summary.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


if __name__ == "__main__":
    print(write(Path(sys.argv[1])).read_text())
