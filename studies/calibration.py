"""Calibrate the paper's open parameters on its rate figure (0.122 s), then predict its force figure.

    .venv/bin/python -m studies.calibration            # build/results/calibration/, prints the tables

Both schemes are tuned by the paper's rule (studies/tuning.py: linear proposal, gains raised on the
sqrt(2) ladder until the next rung is unstable in the co-simulation). Stages (each resumes from
what is stored in the output folder):

1. **Linear map** (`map.csv`): a Latin hypercube over the open parameters (studies/paper_set.py
   OPEN); per point the linear rule for the rate scheme (proposal, gain margin, the last linearly
   stable rung) and the z step response of the linear closed loop at that rung: 2 % and 5 %
   settling, first time at 98 % of the move.
2. **The paper's own knob**: c alone (the paper: "the damping coefficient was adjusted"), the rest
   at the reference values, bisected on the linear map's measure to 0.122 s. This point is the
   representative calibrated set (`CALIBRATED` in studies/paper_set.py, the paper_* scenarios).
3. **Co-simulation of the rate rule** (`harness sweep` on Dask, `rate/`): the representative and
   up to `--candidates` - 1 map points inside the linear region, at the rungs around the linear
   limit until the co-simulated edge is bracketed; a candidate is calibrated when its co-simulated
   2 % settling is within 10 % of 0.122 s.
4. **Prediction** (`force/`, `force_ff/`): at every calibrated candidate, with no further change,
   the force scheme tuned by the same rule; its settling is the prediction of the paper's 0.058 s.

Writes `candidates.csv` and `summary.md` (the README table) and prints the wall time.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from buildtools.build import scenario_path
from fmus.common.parameters import PlatformParameters
from fmus.common.schemes import Scheme
from fmus.controllers.design.linear_analysis import (
    LinearModel,
    gain_margin,
    linear_model,
    propose_force_gains,
    propose_rate_gains,
    scaled_gains,
    step_response,
)
from fmus.controllers.force_controller.force_control import ForceGains
from fmus.controllers.rate_controller.rate_control import RateGains
from harness.metrics import StepMetrics, step_metrics
from studies.paper_set import OPEN, apply, fmu_sets, reference_values
from studies.tuning import LADDER, edge_rung, gain_sets, growth_ratio

TARGET = 0.122  # s: the paper's rate scheme, "The final position is obtained in 0.122s"
TOLERANCE = 0.10
PAPER_FORCE = 0.058  # s: "The final z-position is reached in 0.058s"
PAPER_IMPROVEMENT = 0.53
STEP = 2e-3  # m: the paper's move in z
RATE_KV_RATIOS = np.array([0.0, 1e-4, 1e-3, 1e-2])  # kv / kp grid of the rate proposal
FORCE_ZETA, FORCE_ZETA_MIN = 0.7, 0.2  # as the shipped force proposal (fmus/controllers/design/gains.py)
#: co-simulated runs: stop time (s) and the stability-check window (s) per scheme
RUNS = {"rate": ("step_rate", 0.7, 0.2), "force": ("step_force", 0.4, 0.1),
        "force_ff": ("step_force_ff", 0.4, 0.1)}
READINGS = ("settling_time", "settling_time_5", "time_to_98")


# --------------------------------------------------------------------------- the linear rule
@dataclass(frozen=True)
class LinearRule:
    """The paper's rule as the linear analysis sees it, and the linear z response at its rung."""

    proposal: RateGains | ForceGains
    margin: float  # linear gain margin of the proposal
    rung: int  # last linearly stable rung: gains = proposal x sqrt(2)^rung
    response: StepMetrics  # linear z step response at that rung

    @property
    def gains(self) -> RateGains | ForceGains:
        return scaled_gains(self.proposal, LADDER**self.rung)


def _rate_proposal(model: LinearModel) -> RateGains:
    return propose_rate_gains(model, kv_ratio_grid=RATE_KV_RATIOS).gains


def _force_proposal(model: LinearModel) -> ForceGains:
    return propose_force_gains(model, zeta=FORCE_ZETA, zeta_min=FORCE_ZETA_MIN).gains


#: each scheme's gain proposal (the paper's rule) with the settings above
PROPOSAL_OF = {Scheme.RATE: _rate_proposal, Scheme.FORCE: _force_proposal}


def linear_rule(p: PlatformParameters, scheme: Scheme | str, t_end: float = 1.5) -> LinearRule:
    """Proposal, gain margin, last stable rung and the linear z step response there."""
    model = linear_model(params=p)
    prop = PROPOSAL_OF[Scheme.parse(scheme)](model)
    margin = gain_margin(model, scheme, prop)
    rung = edge_rung(margin)
    response = step_response(model, scheme, scaled_gains(prop, LADDER**rung), np.array([0, 0, STEP, 0, 0, 0]),
                             np.linspace(0.0, t_end, 3001))
    z0 = p.nominal_pose[2]
    return LinearRule(prop, margin, rung, step_metrics(response.t, z0 + response.q[:, 2], 0.0, z0, z0 + STEP))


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
@dataclass
class Candidate:
    """One parameter point on its way through the co-simulated rule."""

    label: str
    point: dict[str, float]
    proposal: RateGains | ForceGains | None = None
    linear_rung: int = 0
    linear_time: float = math.nan
    tested: dict[int, float] | None = None  # rung -> co-simulated growth ratio (inf: failed run)
    rows: dict[int, dict[str, str]] | None = None

    def stable(self, k: int) -> bool:
        """Rung k decayed in the co-simulation: the platform's speed fell over the last two windows
        and z settled (a run that saturates into a bounded oscillation or drifts off is not stable)."""
        return self.tested[k] < 1.0 and math.isfinite(_f(self.rows.get(k), "settling_time"))

    def chosen(self) -> int | None:
        """The rule's rung: the one below the lowest unstable rung, once both were co-simulated."""
        tested = self.tested or {}
        unstable = [k for k in tested if not self.stable(k)]
        if not unstable:
            return None
        k = min(unstable) - 1
        return k if k in tested else None

    def next_rungs(self) -> list[int]:
        tested = self.tested or {}
        if not tested:
            return [self.linear_rung, self.linear_rung + 1]
        unstable = [k for k in tested if not self.stable(k)]
        if not unstable:
            return [max(tested) + 1]
        k = min(unstable) - 1
        return [] if k in tested or k < 0 else [k]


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
    from harness.recorder import read_csv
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


def _f(row: dict[str, str] | None, name: str) -> float:
    try:
        return float(row[name]) if row else math.nan
    except (TypeError, ValueError, KeyError):
        return math.nan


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
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    from harness.errors import HarnessError
    from harness.folder_lock import folder_lock

    try:
        with folder_lock(args.out, "studies.calibration"):  # one writer of the folder at a time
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
