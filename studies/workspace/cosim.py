"""The co-simulated sample: variants chosen from the linear map, run by `harness sweep` on Dask, and
cosim.csv (the sweep's metrics beside the linear prediction of the same move at the same pose).

Every planned variant (pose, payload, move) runs on the three scenario archives (step_rate,
step_force, step_force_ff), so M co-simulated rows need ceil(M / 3) planned variants. Half of them
are the map's worst (pose, payload) by eight criteria (each scheme's gain margin, least damping and
linear settling, cond(H), the holding-force ratio), the rest uniform over the map; the nominal pose at
each payload comes first. Moves: the paper's +2 mm in z, and 1 mm in x, 1 mm in y, 2 mrad in alpha.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from buildtools.scenarios import scenario_named
from fmus.common.kinematics import Geometry
from fmus.common.parameters import REFERENCE
from fmus.common.vocabulary import PLATFORM, POSE, SETPOINT, TOP_MASS, column
from fmus.controllers.design.linear_analysis import closed_loop_poles, gain_margin, linear_model
from harness.metrics import POSE_AXES
from studies.workspace.linear import SCHEMES, holding_forces, linear_response
from studies.workspace.reach import POSE_NAMES, reach

#: the co-simulated scenarios and their schemes (the scenario records')
SCENARIOS = {name: scenario_named(name).scheme for name in ("step_rate", "step_force", "step_force_ff")}
MOVES = {"z": (2, 2e-3), "x": (0, 1e-3), "y": (1, 1e-3), "alpha": (3, 2e-3)}
WORST = (("rate", "gain_margin", 1), ("rate", "min_damping", 1), ("rate", "settling_time", -1),
         ("force", "gain_margin", 1), ("force", "min_damping", 1), ("force", "settling_time", -1),
         ("force", "cond_H", -1), ("force", "hold_ratio", -1))
AGREE = 0.25  # linear and co-simulated settling "agree" within 25 %


def plan(table: dict[str, np.ndarray], n_planned: int, rng: np.random.Generator) -> list[dict]:
    """Planned variants: pose (6), payload, move axis and size, the reason it was chosen."""
    scheme = table["scheme"]
    pairs = np.flatnonzero(scheme == "force")  # one index per (pose, payload)
    key = {s: {} for s in SCHEMES}
    for i in range(len(scheme)):
        key[scheme[i]][(tuple(table[n][i] for n in POSE_NAMES), table["payload"][i])] = i
    chosen: list[tuple[int, str]] = []
    seen: set[int] = set()

    def add(i: int, why: str) -> None:
        if i not in seen and len(chosen) < n_planned:
            seen.add(i)
            chosen.append((i, why))

    nominal = tuple(REFERENCE.nominal_pose)
    for i in pairs:
        if tuple(table[n][i] for n in POSE_NAMES) == nominal:
            add(int(i), "nominal")
    per = max(1, (n_planned // 2) // len(WORST))
    for sch, col, sign in WORST:
        rows = np.flatnonzero((scheme == sch) & np.isfinite(table[col]))
        order = rows[np.argsort(sign * table[col][rows], kind="stable")]
        for j in order[:per]:
            pk = (tuple(table[n][j] for n in POSE_NAMES), table["payload"][j])
            add(int(key["force"][pk]), f"worst {sch} {col}")
    extra = []  # further random candidates, in the same order, for topping up
    for i in rng.permutation(pairs):
        if len(chosen) < n_planned:
            add(int(i), "random")
        elif int(i) not in seen:
            extra.append(int(i))
    axes = list(MOVES)

    def variant(k: int, i: int, why: str) -> dict:
        axis = "z" if why != "random" else axes[k % len(axes)]
        return {"variant": f"v{k:05d}", **{n: float(table[n][i]) for n in POSE_NAMES},
                "payload": float(table["payload"][i]), "move_axis": axis,
                "move_size": MOVES[axis][1], "chosen_as": why}

    # a pose can be in the map twice (the nominal pose is also a grid point): drop repeated variants
    # (same pose, payload and move) and top up with further random ones, so n_planned are distinct
    out, keys = [], set()
    candidates = [(k, i, why) for k, (i, why) in enumerate(chosen)]
    candidates += [(len(chosen) + j, i, "random") for j, i in enumerate(extra)]
    for k, i, why in candidates:
        v = variant(k, i, why)
        vk = (tuple(v[n] for n in POSE_NAMES), v["payload"], v["move_axis"])
        if vk not in keys and len(out) < n_planned:
            keys.add(vk)
            out.append(v)
    return out


def _num(v: float) -> str:
    return repr(float(v))


def write_spec(planned: Sequence[dict], path: Path, stop_time: float | None) -> None:
    """The sweep SPEC: one [[variant]] per planned variant, starting at rest at its pose."""
    lines = ['[sweep]', 'name = "workspace"', 'metric = "settling_time"']
    if stop_time is not None:
        lines.append(f"stop_time = {_num(stop_time)}")
    lines += ["", "[set]", f'"{column(SETPOINT, "profile")}" = 0', f'"{column(SETPOINT, "t_start")}" = 0.1',
              ""]
    for p in planned:
        lines += ["[[variant]]", f'label = "{p["variant"]}"',
                  f'"{column(PLATFORM, TOP_MASS)}" = {_num(p["payload"])}']
        k, size = MOVES[p["move_axis"]]
        for j, n in enumerate(POSE_NAMES):
            lines += [f'"platform.{n}0" = {_num(p[n])}', f'"setpoint.{n}_0" = {_num(p[n])}',
                      f'"setpoint.{n}_1" = {_num(p[n] + (size if j == k else 0.0))}']
        lines.append("")
    path.write_text("\n".join(lines), encoding="utf-8")


def predictions(p: dict) -> dict[str, dict[str, float]]:
    """The linear prediction of a planned variant per scheme (keys prefixed lin_)."""
    pose = np.array([p[n] for n in POSE_NAMES])
    model = linear_model(pose, top_mass=p["payload"])
    k, size = MOVES[p["move_axis"]]
    move = np.zeros(6)
    move[k] = size
    final = reach((pose + move)[None])
    out = {}
    for scheme, gains in SCHEMES.items():
        poles = closed_loop_poles(model, scheme, gains)
        decay = -float(poles.real.max())
        row = {"lin_decay_rate": decay, "final_in_stroke": bool(final.stroke_ok[0]),
               "lin_gain_margin": gain_margin(model, scheme, gains, rel_tol=1e-2, allow_unstable=True)}
        if decay > 0:
            lr = linear_response(model, scheme, move, decay)
            row |= {f"lin_{c}": v for c, v in lr.items() if c != "axis"}
        if scheme == "force":
            F = holding_forces(pose, p["payload"], Geometry.reference())
            sag = -(model.H @ F) / np.asarray(gains.Kp)
            row["lin_sag"] = float(sag[k])
        out[scheme] = row
    return out


def classify(row: dict, scenario: str) -> str:
    """Why a variant failed, or '' (one word per reason, ';'-separated)."""
    why = []
    if row.get("status") != "ok":
        why.append("error")
    elif not math.isfinite(_f(row.get("settling_time"))):
        why.append("not_settled")
    if _f(row.get("lin_gain_margin")) < 1.0 or _f(row.get("lin_decay_rate")) <= 0:
        why.append("linearly_unstable")
    if _f(row.get("lin_spool_peak_ratio")) > 1.0:
        why.append("spool_saturation")
    if not row.get("final_in_stroke", True):
        why.append("end_stop")
    if scenario == "step_force_ff" and abs(_f(row.get("steady_state_error"))) > 0.02 * row["move_size"]:
        why.append("feedforward_error")
    return ";".join(why)


def _f(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def merge(planned: Sequence[dict], sweep_rows: Sequence[dict]) -> list[dict]:
    """cosim.csv rows: the sweep's metrics with the plan and the linear prediction beside them."""
    by_label = {p["variant"]: p for p in planned}
    pred = {p["variant"]: predictions(p) for p in planned}
    keep = ("key", "status", "error", "rise_time", "settling_time", "overshoot", "steady_state_error",
            *(f"peak_dev_{a}" for a in POSE_AXES), "wall_time_s", "worker")
    out = []
    for r in sweep_rows:
        p = by_label.get(r.get("variant", ""))
        if p is None:
            continue
        scenario = r["scenario"]
        scheme = SCENARIOS.get(scenario, "force")
        row = {"scenario": scenario, "scheme": scheme, **p, **{c: r.get(c, "") for c in keep}}
        lin = dict(pred[p["variant"]][scheme])
        if scenario == "step_force_ff":
            lin["lin_sag"] = 0.0  # the feed-forward cancels the held load
        if scheme == "rate":
            lin["lin_sag"] = math.nan
        lin["lin_steady_state_error"] = -lin.pop("lin_sag")
        row |= lin
        s, ls = _f(row["settling_time"]), _f(row.get("lin_settling_time"))
        row["settling_rel_diff"] = (s - ls) / ls if math.isfinite(s) and ls > 0 else math.nan
        row["failure"] = classify(row, scenario)
        out.append(row)
    return out


def variant_sets(p: dict) -> list[str]:
    """`--set` overrides of a planned variant for `harness run` (the same values the SPEC holds)."""
    k, size = MOVES[p["move_axis"]]
    sets = [f"{column(SETPOINT, 'profile')}=0", f"{column(SETPOINT, 't_start')}=0.1",
            f"{column(PLATFORM, TOP_MASS)}={float(p['payload'])!r}"]
    for j, n in enumerate(POSE_NAMES):
        v = float(p[n])
        sets += [f"platform.{n}0={v!r}", f"setpoint.{n}_0={v!r}",
                 f"setpoint.{n}_1={v + (size if j == k else 0.0)!r}"]
    return sets


def worst_rows(rows: Sequence[dict]) -> list[dict]:
    """Per scenario, the nominal 250 kg paper's move and the z move that settles slowest (or not)."""
    picked = []
    for sc in SCENARIOS:
        sub = [r for r in rows if r["scenario"] == sc and r["move_axis"] == "z"]
        nominal = [r for r in sub if r["chosen_as"] == "nominal" and float(r["payload"]) == 250.0]
        others = [r for r in sub if r not in nominal]
        if not others:
            continue

        def badness(r: dict) -> float:
            s = _f(r["settling_time"])
            return math.inf if r["status"] != "ok" or not math.isfinite(s) else s

        worst = max(others, key=badness)
        picked += [*nominal[:1], worst]
    return picked


def rerun(rows: Sequence[dict], folder: Path, stop_time: float | None) -> list[tuple[dict, Path]]:
    """Run the given variants again with `harness run`, recording the pose; (row, trace CSV) pairs.
    A run that fails part-way keeps the rows up to the failure."""
    from buildtools.build import scenario_path
    from harness.errors import HarnessError
    from harness.run import RunOptions, run_scenario

    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for r in rows:
        path = folder / f"{r['scenario']}_{r['variant']}.csv"
        if not path.is_file():
            opts = RunOptions(stop_time=stop_time, output=path, progress=False, interval=1e-3,
                              variables=[column(PLATFORM, a) for a in POSE[:3]], sets=variant_sets(r))
            with contextlib.suppress(HarnessError):  # a failed run's partial trace is the finding
                run_scenario(scenario_path(r["scenario"]), opts)
        if path.is_file():
            out.append((r, path))
    return out
