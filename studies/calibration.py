"""Calibrate the paper's open parameters on its rate figure (0.122 s), then predict its force figure.

    .venv/bin/python -m studies.calibration            # build/results/calibration/, prints the tables
    .venv/bin/python -m studies.calibration --targets rate,force [--apply]  # both figures (below)
    .venv/bin/python -m studies.calibration --update-readme   # README paper table from docs/results

Both schemes are tuned by the paper's rule (studies/tuning.py: linear proposal, gains raised on the
sqrt(2) ladder until the next rung is unstable in the co-simulation). Stages (each resumes from
what is stored in the output folder):

1. **Linear map** (`map.csv`): a Latin hypercube over the open parameters (studies/paper_set.py
   OPEN); per point the linear rule for the rate scheme (proposal, gain margin, the last linearly
   stable rung) and the z step response of the linear closed loop at that rung: 2 % and 5 %
   settling, first time at 98 % of the move.
2. **The paper's own knob**: c alone (the paper: "the damping coefficient was adjusted"), the rest
   at the reference values, bisected on the linear map's measure to 0.122 s. This point is the
   rate-only set (`RATE_ONLY` in studies/paper_set.py).
3. **Co-simulation of the rate rule** (`harness sweep` on Dask, `rate/`): the representative and
   up to `--candidates` - 1 map points inside the linear region, at the rungs around the linear
   limit until the co-simulated edge is bracketed; a candidate is calibrated when its co-simulated
   2 % settling is within 10 % of 0.122 s.
4. **Prediction** (`force/`, `force_ff/`): at every calibrated candidate, with no further change,
   the force scheme tuned by the same rule; its settling is the prediction of the paper's 0.058 s.

Writes `candidates.csv` and `summary.md` (the rate-only region of the README table) and prints the
wall time. `--targets rate,force` calibrates on both figures instead (studies/joint_calibration.py:
one parameter per figure, the identifiability table, the half-step check; `--apply` writes the sets
the paper_* scenarios carry, studies/paper_set.json).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from buildtools.build import scenario_path
from fmus.controllers.design.linear_analysis import (
    scaled_gains,
)
from fmus.controllers.force_controller.force_control import ForceGains
from fmus.controllers.rate_controller.rate_control import RateGains
from studies.paper_rule import (  # noqa: F401 - re-exported: studies.calibration.X stays a name
    FORCE_ZETA,
    FORCE_ZETA_MIN,
    PAPER_FORCE,
    PAPER_IMPROVEMENT,
    RATE_KV_RATIOS,
    READINGS,
    RUNS,
    STEP,
    TARGET,
    TOLERANCE,
    Candidate,
    LinearRule,
    _f,
    linear_rule,
)
from studies.paper_set import OPEN, apply, fmu_sets, reference_values
from studies.tuning import LADDER, gain_sets, growth_ratio


# --------------------------------------------------------------------------- stage 1: the map
def sample_points(n: int, seed: int = 14) -> list[dict[str, float]]:
    """n points of a Latin hypercube over OPEN (log scale where the parameter says so)."""
    from scipy.stats import qmc

    u = qmc.LatinHypercube(d=len(OPEN), seed=seed).random(n)
    points = []
    for row in u:
        point = {}
        for o, x in zip(OPEN, row, strict=True):
            point[o.name] = (math.exp(math.log(o.low) + x * math.log(o.high / o.low)) if o.log
                             else o.low + x * (o.high - o.low))
        points.append(point)
    return points


def _read_csv(path: Path) -> list[dict[str, str]]:
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def linear_map(out: Path, n: int) -> list[dict[str, float]]:
    """Stage 1, resumable: one row per sample appended to map.csv."""
    path = out / "map.csv"
    rows = [{k: float(v) for k, v in r.items()} for r in _read_csv(path)]
    done = {int(r["index"]) for r in rows}
    fields = ["index", *(o.name for o in OPEN), "kp", "kv", "margin", "rung", *READINGS]
    new = not path.exists()
    with path.open("a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        if new:
            writer.writeheader()
        for i, point in enumerate(sample_points(n)):
            if i in done:
                continue
            rule = linear_rule(apply(point), "rate")
            row = {"index": i, **point, "kp": rule.gains.kp, "kv": rule.gains.kv, "margin": rule.margin,
                   "rung": rule.rung, **{r: getattr(rule.response, r) for r in READINGS}}
            writer.writerow(row)
            f.flush()
            rows.append(row)
    return sorted(rows, key=lambda r: r["index"])


def in_region(value: float) -> bool:
    return math.isfinite(value) and abs(value / TARGET - 1.0) <= TOLERANCE


# --------------------------------------------------------------------------- stage 2: c alone
def calibrate_c(reading: str = "settling_time", iterations: int = 14) -> float:
    """c (N.s/m) at which the linear rule's rate response, the rest at the reference, takes TARGET."""
    o = next(o for o in OPEN if o.name == "c")
    lo, hi = math.log(o.low), math.log(o.high)

    def time_at(log_c: float) -> float:
        value = getattr(linear_rule(apply({"c": math.exp(log_c)}), "rate").response, reading)
        return value if math.isfinite(value) else math.inf  # not reached within the response: slow

    if not time_at(hi) < TARGET < time_at(lo):
        return math.nan
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if time_at(mid) > TARGET else (lo, mid)
    return math.exp(0.5 * (lo + hi))


# --------------------------------------------------------------------------- stages 3, 4: co-simulation
def _toml_value(text: str) -> str:
    value = float(text)
    return repr(value)


def _write_spec(path: Path, stop: float, variants: Sequence[tuple[str, list[str]]]) -> Path:
    lines = ["[sweep]", f'name = "{path.stem}"', f"stop_time = {stop!r}", ""]
    for label, sets in variants:
        lines.append("[[variant]]")
        lines.append(f'label = "{label}"')
        for s in sets:
            name, value = s.split("=", 1)
            lines.append(f'"{name}" = {_toml_value(value)}')
        lines.append("")
    path.write_text("\n".join(lines))
    return path


def _growth_cache(folder: Path) -> dict[str, float]:
    path = folder / "growth.json"
    return json.loads(path.read_text()) if path.exists() else {}


def cosim(run: str, candidates: Sequence[Candidate], out: Path, workers: int,
          gains_of: dict[str, RateGains | ForceGains] | None = None, rounds: int = 5) -> None:
    """Run the rule's ladder in the co-simulation (`harness sweep`) until every candidate's edge is
    bracketed; with `gains_of` only those fixed gains (one run per candidate, no ladder)."""
    from harness.results import read_csv
    from harness.sweep import run_sweep
    from harness.sweep.store import read_results

    scenario, stop, window = RUNS[run]
    folder = out / run
    folder.mkdir(parents=True, exist_ok=True)
    growth = _growth_cache(folder)
    variants: dict[str, list[str]] = {}
    for c in candidates:
        c.tested, c.rows = {}, {}
    for _ in range(rounds):
        todo = {c.label: ([0] if gains_of else c.next_rungs()) for c in candidates}
        if gains_of and all(c.rows for c in candidates):
            break
        if not gains_of and not any(todo.values()):
            break
        for c in candidates:
            for k in todo[c.label]:
                gains = gains_of[c.label] if gains_of else scaled_gains(c.proposal, LADDER**k)
                variants[f"{c.label}@k{k}"] = fmu_sets(apply(c.point)) + gain_sets(gains)
        spec = _write_spec(folder / f"{run}.toml", stop, list(variants.items()))
        run_sweep(scenario_path(scenario), spec, folder, workers=workers, save_traces=True, progress=False,
                  log=lambda _text: None)
        for row in read_results(folder / "results.csv"):
            label, k = row["variant"].rsplit("@k", 1)
            trace = folder / "traces" / f"{scenario}_{row['key']}.csv"
            if row["key"] not in growth:
                if row["status"] == "ok" and trace.exists():
                    cols = read_csv(trace)
                    growth[row["key"]] = growth_ratio(cols["time"], cols, window)
                else:
                    growth[row["key"]] = math.inf
                (folder / "growth.json").write_text(json.dumps(growth, indent=1))
            if trace.exists():
                trace.unlink()  # large; its growth ratio is stored
            cand = next((c for c in candidates if c.label == label), None)
            if cand is not None and row["variant"] in variants:
                cand.tested[int(k)] = growth[row["key"]]
                cand.rows[int(k)] = row


# --------------------------------------------------------------------------- the study
def calibrated(c: Candidate) -> bool:
    """The co-simulated rule's 2 % settling is within TOLERANCE of TARGET."""
    k = c.chosen()
    return k is not None and in_region(_f(c.rows[k], "settling_time"))


def choose_candidates(map_rows: list[dict[str, float]], c_star: float, n: int) -> list[Candidate]:
    """The c-only point, then map points of the linear region spread over c (evenly in rank)."""
    ref = reference_values()
    cands = [Candidate("reference", ref)]  # not calibrated: the reference set under the paper's rule
    cands += [Candidate("c_only", {**ref, "c": c_star})] if math.isfinite(c_star) else []
    region = sorted((r for r in map_rows if in_region(r["settling_time"])), key=lambda r: r["c"])
    take = n - len(cands) + 1  # the reference does not count
    if region and take > 0:
        idx = sorted({round(i * (len(region) - 1) / max(take - 1, 1)) for i in range(take)})
        for i in idx:
            r = region[i]
            cands.append(Candidate(f"map{int(r['index'])}", {o.name: r[o.name] for o in OPEN}))
    return cands


def run_study(out: Path, samples: int, n_candidates: int, workers: int) -> dict[str, object]:
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows = linear_map(out, samples)
    t_map = time.perf_counter() - t0
    c_star = calibrate_c()
    (out / "c_only.json").write_text(json.dumps({"c": c_star}))
    cands = choose_candidates(rows, c_star, n_candidates)
    for c in cands:
        rule = linear_rule(apply(c.point), "rate")
        c.proposal, c.linear_rung, c.linear_time = rule.proposal, rule.rung, rule.response.settling_time
    t1 = time.perf_counter()
    cosim("rate", cands, out, workers)
    force = [Candidate(c.label, c.point) for c in cands if c.label == "reference" or calibrated(c)]
    for c in force:
        rule = linear_rule(apply(c.point), "force", t_end=0.3)
        c.proposal, c.linear_rung, c.linear_time = rule.proposal, rule.rung, rule.response.settling_time
    cosim("force", force, out, workers)
    chosen_force = {c.label: scaled_gains(c.proposal, LADDER ** c.chosen())
                    for c in force if c.chosen() is not None}
    ff = [Candidate(c.label, c.point) for c in force if c.label in chosen_force]
    cosim("force_ff", ff, out, workers, gains_of=chosen_force)
    t_cosim = time.perf_counter() - t1
    table = write_tables(out, cands, force, ff)
    return {"samples": len(rows), "in_region": sum(in_region(r["settling_time"]) for r in rows),
            "map_s": t_map, "cosim_s": t_cosim, "c_star": c_star, "table": table,
            "runs": sum(len(c.tested or {}) for c in (*cands, *force, *ff))}


def write_tables(out: Path, rate: Sequence[Candidate], force: Sequence[Candidate],
                 ff: Sequence[Candidate]) -> str:
    by = {c.label: c for c in force}
    by_ff = {c.label: c for c in ff}
    fields = ["label", *(o.name for o in OPEN), "rate_linear_rung", "rate_rung", "rate_kp", "rate_kv",
              *(f"rate_{r}" for r in READINGS), "rate_growth_at_rung", "rate_growth_next",
              "force_linear_rung", "force_rung", "force_scale", *(f"force_{r}" for r in READINGS),
              "force_sag_m", *(f"force_ff_{r}" for r in READINGS), "ratio", "improvement"]
    lines = ["| candidate | c N.s/m | mass kg | rate rung (linear) | rate 2 % s | rate 5 % s | rate 98 % s "
             "| force rung (linear) | force 2 % s | force 5 % s | force sag um | force+ff 2 % s | ratio "
             "| improvement |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    table_rows = []
    for c in rate:
        k = c.chosen()
        row_r = c.rows.get(k) if k is not None else None
        f = by.get(c.label)
        kf = f.chosen() if f else None
        row_f = f.rows.get(kf) if f and kf is not None else None
        row_ff = by_ff[c.label].rows.get(0) if c.label in by_ff else None
        t_r, t_f = _f(row_r, "settling_time"), _f(row_f, "settling_time")
        g = scaled_gains(c.proposal, LADDER**k) if k is not None else None
        rec = {"label": c.label, **c.point, "rate_linear_rung": c.linear_rung, "rate_rung": k,
               "rate_kp": g.kp if g else math.nan, "rate_kv": g.kv if g else math.nan,
               **{f"rate_{r}": _f(row_r, r) for r in READINGS},
               "rate_growth_at_rung": c.tested.get(k, math.nan) if k is not None else math.nan,
               "rate_growth_next": c.tested.get(k + 1, math.nan) if k is not None else math.nan,
               "force_linear_rung": f.linear_rung if f else math.nan, "force_rung": kf,
               "force_scale": LADDER**kf if kf is not None else math.nan,
               **{f"force_{r}": _f(row_f, r) for r in READINGS},
               "force_sag_m": _f(row_f, "steady_state_error"),
               **{f"force_ff_{r}": _f(row_ff, r) for r in READINGS},
               "ratio": t_f / t_r, "improvement": 1 - t_f / t_r}
        table_rows.append(rec)
        lines.append(
            f"| {c.label} | {c.point['c']:.3g} | {c.point['top_mass']:.0f} | {k} ({c.linear_rung}) | "
            f"{rec['rate_settling_time']:.3f} | {rec['rate_settling_time_5']:.3f} | "
            f"{rec['rate_time_to_98']:.3f} | "
            f"{kf} ({rec['force_linear_rung']}) | {t_f:.3f} | {rec['force_settling_time_5']:.3f} | "
            f"{1e6 * rec['force_sag_m']:.0f} | {rec['force_ff_settling_time']:.3f} | {rec['ratio']:.2f} | "
            f"{100 * rec['improvement']:.0f} % |")
    with (out / "candidates.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields)
        writer.writeheader()
        writer.writerows(table_rows)
    cal = [r for r, c in zip(table_rows, rate, strict=True) if calibrated(c) and math.isfinite(r["ratio"])]
    if cal:
        def span(key: str, scale: float = 1.0) -> str:
            v = [scale * r[key] for r in cal]
            return f"{min(v):.3g} .. {max(v):.3g}"
        lines += ["", f"calibrated region ({len(cal)} candidates within {100 * TOLERANCE:.0f} % of "
                  f"{TARGET} s): "
                  f"rate {span('rate_settling_time')} s; predicted force {span('force_settling_time')} s "
                  f"(paper {PAPER_FORCE} s); improvement {span('improvement', 100)} % "
                  f"(paper {100 * PAPER_IMPROVEMENT:.0f} %); c {span('c')} N.s/m, "
                  f"c / top mass {min(r['c'] / r['top_mass'] for r in cal):.0f} .. "
                  f"{max(r['c'] / r['top_mass'] for r in cal):.0f} 1/s"]
    text = "\n".join(lines) + "\n"
    (out / "summary.md").write_text(text)
    return text


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("build/results/calibration"))
    parser.add_argument("--samples", type=int, default=300, help="points of the linear map")
    parser.add_argument("--candidates", type=int, default=8, help="points confirmed by co-simulation")
    parser.add_argument("--workers", type=int, default=2, help="Dask workers (0: serial, no Dask)")
    parser.add_argument("--targets", default="rate",
                        help="rate: calibrate on the rate figure, predict the force figure (default); "
                             "rate,force: calibrate on both (studies/joint_calibration.py, in OUT/joint/)")
    parser.add_argument("--no-sensitivity", action="store_true",
                        help="rate,force: skip the identifiability table")
    parser.add_argument("--apply", action="store_true",
                        help="rate,force: write the calibrated set (studies/paper_set.json) and the paper_* "
                             "scenario sources (ssp/generate.py)")
    parser.add_argument("--update-readme", action="store_true",
                        help="only rewrite the README's paper table from the saved results (docs/results)")
    parser.add_argument("--print-sets", metavar="SET",
                        help="only print the --set values that make the paper_* archives run calibrated "
                             "set SET of studies/paper_set.json (rate_only, joint)")
    args = parser.parse_args(argv)
    targets = tuple(t.strip() for t in args.targets.split(","))
    from harness.errors import HarnessError
    from harness.folder_lock import folder_lock

    if args.print_sets or args.update_readme:  # reads the saved results only; writes no study folder
        from studies import joint_calibration

        return joint_calibration.main_joint(args, targets)
    t0 = time.perf_counter()
    try:
        with folder_lock(args.out, "studies.calibration"):  # one writer of the folder at a time
            if targets != ("rate",):
                from studies import joint_calibration

                return joint_calibration.main_joint(args, targets)
            result = run_study(args.out, args.samples, args.candidates, args.workers)
    except HarnessError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(result["table"])
    print(f"linear map: {result['samples']} points, {result['in_region']} within 10 % of {TARGET} s "
          f"({result['map_s']:.0f} s); c alone: {result['c_star']:.4g} N.s/m; "
          f"co-simulated runs: {result['runs']} ({result['cosim_s']:.0f} s)")
    print(f"wall time {time.perf_counter() - t0:.0f} s; results in {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
