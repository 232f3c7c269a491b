"""Calibrate on both of the paper's figures at once: the rate scheme's 0.122 s and the force scheme's
0.058 s (2 % settling of the z move, both schemes tuned by the paper's rule, studies/tuning.py).

    .venv/bin/python -m studies.calibration --targets rate,force      # build/results/calibration/joint/

The rate figure is small-signal (the servovalves never saturate), so the linear analysis predicts
it and it pins the damping per unit mass (c); the force figure is a large-signal one (the 2 mm move
saturates every proportional spool for its first milliseconds), so it follows the valves' speed,
which the rule's re-tuned rate loop does not see. Two parameters therefore move from the reference
set, one per figure (`KNOBS`: c for the rate figure, the rated flow for the force figure), found by
a block Gauss-Seidel of two bracketed 1-D root finds:

1. c from the linear map's rate figure (bisection, cheap), then corrected on the co-simulated rate
   figure (secant on log c, bracketed);
2. the rated flow from the co-simulated force figure (regula falsi on log q, bracketed inside its
   range), at that c;
3. repeat 1-2 while either co-simulated figure is off by more than `CLOSE`.

Every co-simulated reading is cached (`runs.json`, keyed by the run's scenario, step, stop and
overrides), so a repeated study runs only what is new. Then:

* **identifiability** (`sensitivity`): d figure / d log p for every open parameter by central
  differences of the co-simulation (p x 1.1 and p / 1.1), with the gains held at the same fraction
  of the linear edge of stability as at the calibrated set (the rule without its ladder's jumps);
* **robustness** (`robustness`): both figures at the paper archives' step and at half of it;
* the **alternative knob** for the force figure, the supply pressure: its reach at the bottom of its
  range.

Writes `joint.json` (everything above) in the output folder.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from buildtools.build import REPO_ROOT, scenario_path
from fmus.common.vocabulary import DESIRED, PLATFORM, POSE, SETPOINT, column
from fmus.controllers.design.linear_analysis import gain_margin, linear_model, scaled_gains
from fmus.controllers.force_controller.force_control import ForceGains
from fmus.controllers.rate_controller.rate_control import RateGains
from studies.paper_rule import (
    PAPER_FORCE,
    PAPER_IMPROVEMENT,
    RUNS,
    TARGET,
    TOLERANCE,
    Candidate,
    linear_rule,
)
from studies.paper_set import BY_NAME, OPEN, CalibratedSet, apply, fmu_sets, reference_values, write_sets
from studies.tuning import LADDER, TWIST_COLUMNS, gain_sets, growth_ratio

TARGETS = {"rate": TARGET, "force": PAPER_FORCE}
#: the parameter each figure pins (the one moved from the reference set for it)
KNOBS = {"rate": "c", "force": "tau_prop"}
#: the sign of d figure / d parameter for the parameters the solve moves (the knobs, the alternatives)
SIGN = {"c": -1.0, "tau_prop": 1.0, "q_rated": -1.0, "ps": -1.0}
#: the valve-speed parameters tried as the force figure's knob before the proportional valve's lag
ALTERNATIVES = ("q_rated", "ps")
#: the figures' agreement the joint solve aims at (the checks allow TOLERANCE)
CLOSE = 0.03
#: the archives the calibrated set ships in; their default steps are the runs' steps
PAPER_ARCHIVE = {"rate": "paper_step_rate", "force": "paper_step_force"}
SENSITIVITY_FACTOR = 1.1
READINGS = ("settling_time", "settling_time_5", "time_to_98", "steady_state_error")
#: the pose and the setpoint: what the step metrics read (`archive_reading` records these alone)
POSE_AND_SETPOINT = [column(PLATFORM, a) for a in POSE] + [column(SETPOINT, d) for d in DESIRED]
RECORDED = [*POSE_AND_SETPOINT, *TWIST_COLUMNS]


# --------------------------------------------------------------------------- one co-simulated run
def paper_step(scheme: str) -> float:
    """The communication step (s) of the paper archive of `scheme` (its DefaultExperiment)."""
    from studies.scenario_values import read_system

    return float(read_system(scenario_path(PAPER_ARCHIVE[scheme])).step_size)


class RunCache:
    """Co-simulated readings by run key, kept in a JSON file (written after every new run)."""

    def __init__(self, path: Path, log: Callable[[str], None] = print):
        self.path = path
        self.data: dict[str, dict[str, object]] = json.loads(path.read_text()) if path.exists() else {}
        self.log = log
        self.new_runs = 0

    def run(self, scheme: str, point: Mapping[str, float], gains: RateGains | ForceGains,
            step: float, label: str = "") -> dict[str, object]:
        """The readings of the paper's move under `scheme` at parameter point `point` and `gains`."""
        from harness.errors import HarnessError
        from harness.recorder import read_csv
        from harness.run import RunOptions, run_scenario

        scenario, stop, window = RUNS[scheme]
        sets = fmu_sets(apply(point)) + gain_sets(gains)
        key = hashlib.sha1(json.dumps([scenario, step, stop, sets]).encode()).hexdigest()[:16]
        if key in self.data:
            return self.data[key]
        out = self.path.parent / "run.csv"
        t0 = time.perf_counter()
        try:
            result = run_scenario(scenario_path(scenario), RunOptions(
                stop_time=stop, step=step, output=out, variables=RECORDED, sets=sets, progress=False))
            cols = read_csv(result.output)
            s = result.metrics.step
            row: dict[str, object] = {r: float(getattr(s, r)) for r in READINGS}
            row["growth"] = growth_ratio(cols["time"], cols, window)
            row["status"] = "ok"
        except HarnessError as e:  # a component refused a step: diverged out of its valid range
            row = {r: math.nan for r in READINGS} | {"growth": math.inf, "status": f"failed: {e}"}
        finally:
            out.unlink(missing_ok=True)
        row.update({"scheme": scheme, "step": step, "label": label,
                    "point": {k: float(v) for k, v in point.items()}, "wall_s": time.perf_counter() - t0})
        self.data[key] = row
        self.new_runs += 1
        self.path.write_text(json.dumps(self.data, indent=1, allow_nan=True))
        self.log(f"  {label or scheme}: settling {row['settling_time']:.4g} s, growth {row['growth']:.3g} "
                 f"({row['wall_s']:.0f} s)")
        return row


# --------------------------------------------------------------------------- the paper's rule
@dataclass
class RuleOutcome:
    """The paper's rule at one point for one scheme: the co-simulated rung and its reading."""

    scheme: str
    point: dict[str, float]
    proposal: RateGains | ForceGains
    linear_rung: int
    rung: int | None
    tested: dict[int, float]  # rung -> growth ratio
    readings: dict[int, dict[str, object]]

    @property
    def gains(self) -> RateGains | ForceGains:
        rung = self.rung if self.rung is not None else self.linear_rung
        return scaled_gains(self.proposal, LADDER**rung)

    @property
    def figure(self) -> float:
        return float(self.readings[self.rung]["settling_time"]) if self.rung is not None else math.nan


def apply_rule(cache: RunCache, scheme: str, point: Mapping[str, float], step: float,
               max_runs: int = 6) -> RuleOutcome:
    """Linear proposal and rung, then the co-simulated ladder until the edge is bracketed (the rule's
    bookkeeping is studies.calibration.Candidate's)."""
    rule = linear_rule(apply(point), scheme, t_end=1.5 if scheme == "rate" else 0.3)
    cand = Candidate(scheme, dict(point), rule.proposal, rule.rung, tested={}, rows={})
    for _ in range(max_runs):
        todo = cand.next_rungs()
        if not todo:
            break
        for k in todo:
            row = cache.run(scheme, point, scaled_gains(rule.proposal, LADDER**k), step,
                            label=f"{scheme} rung {k} {_short(point)}")
            cand.tested[k] = float(row["growth"])
            cand.rows[k] = row
    return RuleOutcome(scheme, dict(point), rule.proposal, rule.rung, cand.chosen(), cand.tested, cand.rows)


def _short(point: Mapping[str, float]) -> str:
    ref = reference_values()
    moved = {k: v for k, v in point.items() if not math.isclose(v, ref[k], rel_tol=1e-12)}
    return ", ".join(f"{k}={v:.4g}" for k, v in moved.items()) or "reference"


def misfit(value: float, scheme: str) -> float:
    """Relative distance of a figure from the paper's (nan: not settled)."""
    return value / TARGETS[scheme] - 1.0


# --------------------------------------------------------------------------- the two 1-D solves
def linear_knob(point: Mapping[str, float], scheme: str, name: str, iterations: int = 14) -> float:
    """The value of `name` at which the linear rule's figure of `scheme` (the linear z step response
    at the linear rung, no saturation) is the target, the rest of `point` held: bisection on log(value)
    over its range; nan if the range does not bracket it."""
    o = BY_NAME[name]
    lo, hi = math.log(o.low), math.log(o.high)
    target = TARGETS[scheme]

    def misfit_at(u: float) -> float:
        v = linear_rule(apply({**point, name: math.exp(u)}), scheme, t_end=1.5).response.settling_time
        return SIGN[name] * ((v if math.isfinite(v) else math.inf) - target)  # rises with u

    if not misfit_at(lo) < 0 < misfit_at(hi):
        return math.nan
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if misfit_at(mid) < 0 else (lo, mid)
    return math.exp(0.5 * (lo + hi))


def rounded(value: float, digits: int = 3) -> float:
    """`value` to `digits` significant digits: the precision the calibrated set ships with."""
    return float(f"{value:.{digits - 1}e}")


def solve_knob(cache: RunCache, scheme: str, name: str, point: dict[str, float], step: float, first: float,
               rounds: int = 8, log: Callable[[str], None] = print) -> tuple[float, RuleOutcome, list]:
    """The value of parameter `name` at which the co-simulated figure of `scheme` is its target, the
    rest of `point` held: secant steps on log(value) from `first` until the target is bracketed, then
    regula falsi (Illinois), inside the range of `name`, every value rounded as it ships. Stops when
    within CLOSE or when the bracket is one rounding step wide (the rule's rung or grid jumps across
    the target there). Returns the closest value found, its outcome and every value tried."""
    o = BY_NAME[name]
    lo_lim, hi_lim = math.log(o.low), math.log(o.high)
    tried: list[tuple[float, float, RuleOutcome]] = []  # (value, misfit, outcome)

    def at(u: float) -> float:
        value = rounded(math.exp(u))
        out = apply_rule(cache, scheme, {**point, name: value}, step)
        f = misfit(out.figure, scheme)
        f = f if math.isfinite(f) else 10.0  # no stable rung or not settled: far too slow
        tried.append((value, f, out))
        log(f"{scheme}: {name} = {value:.4g} -> {out.figure:.4g} s (misfit {100 * f:+.1f} %)")
        return f

    def done() -> tuple[float, RuleOutcome, list]:
        best = min(tried, key=lambda r: abs(r[1]))
        return best[0], best[2], [(v, TARGETS[scheme] * (1 + f)) for v, f, _ in tried]

    clamp = lambda u: min(max(u, lo_lim), hi_lim)  # noqa: E731
    sign = SIGN[name]  # d figure / d value
    a = clamp(math.log(first))
    fa = at(a)
    if abs(fa) <= CLOSE:
        return done()
    b = clamp(a - sign * (0.25 if fa > 0 else -0.25))
    fb = at(b)
    for _ in range(rounds):  # bracket it
        if abs(fb) <= CLOSE or fa * fb < 0:
            break
        direction = -sign * (1.0 if fb > 0 else -1.0)
        jump = 0.5
        if fb != fa and abs(fb) < 9:
            jump = min(max(abs(fb * (b - a) / (fb - fa)), 0.1), 1.0)
        if clamp(b + direction * jump) == b:
            log(f"{scheme}: {name} reaches the end of its range without the target")
            return done()
        a, fa, b = b, fb, clamp(b + direction * jump)
        fb = at(b)
    for _ in range(rounds):  # Illinois
        if abs(fb) <= CLOSE or fa * fb > 0 or abs(b - a) < 2.5e-3:
            break
        u = b - fb * (b - a) / (fb - fa)
        u = min(max(u, min(a, b) + 1e-3), max(a, b) - 1e-3)
        fu = at(u)
        if fu * fb < 0:
            a, fa = b, fb
        else:
            fa *= 0.5
        b, fb = u, fu
    return done()


def joint_solve(cache: RunCache, step: Mapping[str, float], iterations: int = 3,
                log: Callable[[str], None] = print) -> dict[str, object]:
    """Block Gauss-Seidel over the two knobs (each: linear screen, then the co-simulated root find);
    returns the calibrated point, both rule outcomes and the iterations."""
    point = reference_values()
    history = []
    outcome: dict[str, RuleOutcome] = {}
    for it in range(iterations):
        for scheme, name in KNOBS.items():
            first = linear_knob(point, scheme, name)
            log(f"iteration {it}, {scheme}: linear screen {name} = {first:.4g} at {_short(point)}")
            start = first if math.isfinite(first) else point[name]
            value, outcome[scheme], tried = solve_knob(cache, scheme, name, point, step[scheme], start,
                                                       log=log)
            point[name] = value
            history.append({"iteration": it, "scheme": scheme, "parameter": name, "linear": first,
                            "value": value, "figure": outcome[scheme].figure, "tried": tried})
        outcome = {s: apply_rule(cache, s, point, step[s]) for s in KNOBS}  # both at the final point
        log(f"iteration {it}: {_short(point)}: rate {outcome['rate'].figure:.4g} s, "
            f"force {outcome['force'].figure:.4g} s")
        if all(abs(misfit(o.figure, s)) <= TOLERANCE for s, o in outcome.items()) and it > 0:
            break
        if all(h["value"] == point[h["parameter"]] for h in history[-2:]) and it > 0:
            break
    return {"point": point, "rate": outcome["rate"], "force": outcome["force"], "history": history}


def alternative_reach(cache: RunCache, point: Mapping[str, float], step: float, name: str,
                      log: Callable[[str], None] = print) -> dict[str, object]:
    """The force figure's root find on a valve-speed parameter `name` instead of the knob (the knob at
    its reference value): where it ends, and whether it reaches the target inside the range."""
    base = {**point, KNOBS["force"]: reference_values()[KNOBS["force"]]}
    value, out, tried = solve_knob(cache, "force", name, base, step, base[name], log=log)
    rate = apply_rule(cache, "rate", {**base, name: value}, paper_step("rate"))
    return {"parameter": name, "value": value, "force": out.figure, "rate": rate.figure,
            "reached": abs(misfit(out.figure, "force")) <= TOLERANCE, "tried": tried,
            "range": [BY_NAME[name].low, BY_NAME[name].high]}


# --------------------------------------------------------------------------- identifiability
def edge_held_gains(point: Mapping[str, float], scheme: str, gains: RateGains | ForceGains,
                    fraction: float) -> RateGains | ForceGains:
    """`gains` scaled so that they sit at `fraction` of the linear edge of stability at `point`."""
    margin = gain_margin(linear_model(params=apply(point)), scheme, gains, allow_unstable=True)
    return scaled_gains(gains, margin * fraction)


def sensitivity(cache: RunCache, point: Mapping[str, float], outcomes: Mapping[str, RuleOutcome],
                step: Mapping[str, float], names: Sequence[str] | None = None) -> list[dict[str, object]]:
    """d figure / d log p (s per unit log) of both figures by central differences at `point`, with
    the gains of two readings of the rule at the perturbed points: `edge` (the calibrated gains
    scaled to the same fraction of the linear edge of stability: smooth) and `rule` (the linear
    proposal of the perturbed point at the calibrated rung: the rule itself, with its grid's jumps;
    `_rule_unstable` counts perturbed runs that no longer decay there)."""
    rows = []
    names = list(names or [o.name for o in OPEN])
    fraction = {s: 1.0 / gain_margin(linear_model(params=apply(point)), s, outcomes[s].gains)
                for s in outcomes}

    def gains_at(p: Mapping[str, float], scheme: str, mode: str) -> RateGains | ForceGains:
        out = outcomes[scheme]
        if mode == "edge":
            return edge_held_gains(p, scheme, out.gains, fraction[scheme])
        return scaled_gains(linear_rule(apply(p), scheme).proposal, LADDER**out.rung)

    for name in names:
        row: dict[str, object] = {"parameter": name, "value": point[name], "unit": BY_NAME[name].unit}
        for mode, suffix in (("edge", ""), ("rule", "_rule")):
            for scheme, out in outcomes.items():
                values, unstable = [], 0
                for f in (SENSITIVITY_FACTOR, 1.0 / SENSITIVITY_FACTOR):
                    p = {**point, name: point[name] * f}
                    r = cache.run(scheme, p, gains_at(p, scheme, mode), step[scheme],
                                  label=f"{scheme} d/d{name} x{f:.3g} ({mode})")
                    ok = float(r["growth"]) < 1.0 and math.isfinite(float(r["settling_time"]))
                    values.append(float(r["settling_time"]) if ok else math.nan)
                    unstable += not ok
                d = (values[0] - values[1]) / (2 * math.log(SENSITIVITY_FACTOR))
                row[f"{scheme}{suffix}_plus"], row[f"{scheme}{suffix}_minus"] = values
                row[f"d_{scheme}{suffix}"] = d
                row[f"d_{scheme}{suffix}_rel"] = d / out.figure  # relative change per unit log p
                row[f"{scheme}{suffix}_unstable"] = unstable
        rows.append(row)
    return rows


def pinning(rows: Sequence[Mapping[str, object]], n: int = 3) -> dict[str, list[str]]:
    """Per figure the `n` parameters with the largest relative sensitivity |d figure / d log p| / figure."""
    def size(r: Mapping[str, object], s: str) -> float:
        v = abs(float(r[f"d_{s}_rel"]))
        return v if math.isfinite(v) else 0.0
    return {s: [r["parameter"] for r in sorted(rows, key=lambda r: -size(r, s))[:n]]
            for s in ("rate", "force")}


# --------------------------------------------------------------------------- the study
def archive_reading(cache: RunCache, scenario: str) -> dict[str, object]:
    """The 2 % settling of a built archive as it ships (its own parameters, gains, step, stop)."""
    from harness.run import RunOptions, run_scenario

    key = f"archive:{scenario}"
    if key not in cache.data:
        out = cache.path.parent / "run.csv"
        try:
            result = run_scenario(scenario_path(scenario), RunOptions(
                output=out, variables=POSE_AND_SETPOINT, progress=False))
            cache.data[key] = {r: float(getattr(result.metrics.step, r)) for r in READINGS}
            cache.data[key]["step"] = result.step
        finally:
            out.unlink(missing_ok=True)
        cache.new_runs += 1
        cache.path.write_text(json.dumps(cache.data, indent=1, allow_nan=True))
    return cache.data[key]


def rate_only_region(out: Path) -> dict[str, object] | None:
    """The spread over the rate-only study's calibrated candidates (its candidates.csv in `out`, from
    `python -m studies.calibration`), or None if that study has not run there."""
    import csv

    path = out / "candidates.csv"
    if not path.exists():
        return None
    with path.open(newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["label"] != "reference"]

    def num(r: Mapping[str, str], k: str) -> float:
        try:
            return float(r[k])
        except (TypeError, ValueError):
            return math.nan

    cal = [r for r in rows if abs(num(r, "rate_settling_time") / TARGET - 1) <= TOLERANCE
           and math.isfinite(num(r, "force_settling_time"))]
    if not cal:
        return None

    def span(k: str) -> list[float]:
        return [min(num(r, k) for r in cal), max(num(r, k) for r in cal)]

    return {"sets": len(cal), "rate": span("rate_settling_time"), "force": span("force_settling_time"),
            "improvement": span("improvement"), "c": span("c")}


def outcome_record(o: RuleOutcome) -> dict[str, object]:
    r = o.readings.get(o.rung, {}) if o.rung is not None else {}
    nxt = o.readings.get(o.rung + 1, {}) if o.rung is not None else {}
    g = o.gains
    gains = ({"kp": g.kp, "kv": g.kv} if isinstance(g, RateGains)
             else {"Kp": list(g.Kp), "Kv": list(g.Kv), "kf": g.kf})
    return {"figure": o.figure, "rung": o.rung, "linear_rung": o.linear_rung,
            "growth_at_rung": o.tested.get(o.rung, math.nan) if o.rung is not None else math.nan,
            "growth_next": o.tested.get(o.rung + 1, math.nan) if o.rung is not None else math.nan,
            "next_settling_time": float(nxt.get("settling_time", math.nan)),
            **{r_: float(r.get(r_, math.nan)) for r_ in READINGS}, "gains": gains}


def run_joint(out: Path, with_sensitivity: bool = True,
              log: Callable[[str], None] = print) -> dict[str, object]:
    """The joint calibration, its identifiability and robustness; writes and returns joint.json."""
    folder = out / "joint"
    folder.mkdir(parents=True, exist_ok=True)
    cache = RunCache(folder / "runs.json", log=log)
    t0 = time.perf_counter()
    step = {s: paper_step(s) for s in ("rate", "force")}
    solved = joint_solve(cache, step, log=log)
    point, rate, force = solved["point"], solved["rate"], solved["force"]
    result: dict[str, object] = {
        "targets": TARGETS, "tolerance": TOLERANCE, "knobs": KNOBS, "step": step,
        "reference": reference_values(), "point": point, "history": solved["history"],
        "rate": outcome_record(rate), "force": outcome_record(force),
    }
    # the rate figure alone (the first rate solve, from the reference set) and the reference set itself
    rate_only = {**reference_values(), KNOBS["rate"]: solved["history"][0]["value"]}
    for label, p in (("rate_only", rate_only), ("reference_rule", reference_values())):
        result[label] = {"point": p, **{s: outcome_record(apply_rule(cache, s, p, step[s])) for s in KNOBS}}
    result["reference_6db"] = {s: archive_reading(cache, RUNS[s][0]) for s in KNOBS}
    result["rate_only_region"] = rate_only_region(out)
    # the force scheme with gravity feed-forward at the same gains
    ff = cache.run("force_ff", point, force.gains, step["force"], label="force_ff at the rung")
    result["force_ff"] = {r: float(ff[r]) for r in READINGS} | {"growth": float(ff["growth"])}
    # robustness: half the archives' step, the same gains
    half = {}
    for s, o in (("rate", rate), ("force", force)):
        r = cache.run(s, point, o.gains, 0.5 * step[s], label=f"{s} at half step")
        half[s] = {"step": 0.5 * step[s], "settling_time": float(r["settling_time"]),
                   "growth": float(r["growth"])}
    result["half_step"] = half
    # the valve-speed alternatives for the force figure's knob
    result["alternatives"] = [alternative_reach(cache, point, step["force"], n, log=log)
                              for n in ALTERNATIVES]
    if with_sensitivity:
        rows = sensitivity(cache, point, {"rate": rate, "force": force}, step)
        result["sensitivity"] = rows
        result["pinned_by"] = pinning(rows)
    result["runs"] = len(cache.data)
    result["new_runs"] = cache.new_runs
    result["wall_s"] = time.perf_counter() - t0
    (folder / "joint.json").write_text(json.dumps(result, indent=1, allow_nan=True))
    return result


def format_summary(result: Mapping[str, object]) -> str:
    """The study's result as text: the calibrated point, both figures, the checks' quantities."""
    p, ref = result["point"], result["reference"]
    r, f = result["rate"], result["force"]
    lines = ["joint set: " + ", ".join(f"{k} = {p[k]:.4g} {BY_NAME[k].unit} (reference {ref[k]:.4g})"
                                        for k in KNOBS.values()),
             f"rate: {r['figure']:.4g} s at rung {r['rung']} (linear {r['linear_rung']}), growth "
             f"{r['growth_at_rung']:.3g}, next rung {r['growth_next']:.3g}",
             f"force: {f['figure']:.4g} s at rung {f['rung']} (linear {f['linear_rung']}), growth "
             f"{f['growth_at_rung']:.3g}, next rung {f['growth_next']:.3g}",
             f"improvement {100 * (1 - f['figure'] / r['figure']):.1f} % (paper 53 %)"]
    half = result.get("half_step", {})
    for s, h in half.items():
        lines.append(f"{s} at half step ({h['step']:.3g} s): {h['settling_time']:.4g} s")
    for row in result.get("sensitivity", []):
        lines.append(f"d/dlog {row['parameter']}: rate {row['d_rate']:+.4f} s, force {row['d_force']:+.4f} s")
    lines.append(f"runs: {result['runs']} cached, {result['new_runs']} new, {result['wall_s']:.0f} s")
    return "\n".join(lines)


# --------------------------------------------------------------------------- shipping the result
SAVED = REPO_ROOT / "docs" / "results" / "paper_calibration.json"
README = REPO_ROOT / "README.md"
BEGIN = ("<!-- BEGIN PAPER CALIBRATION (generated by python -m studies.calibration --update-readme "
         "from {source}) -->")
END = "<!-- END PAPER CALIBRATION -->"


def shipped_set(name: str, point: Mapping[str, float], rate: Mapping[str, object],
                force: Mapping[str, object], note: str) -> CalibratedSet:
    """The set as it ships: the moved parameters and the rule's gains, rounded to 3 digits."""
    ref = reference_values()
    values = {k: rounded(v) for k, v in point.items() if not math.isclose(v, ref[k], rel_tol=1e-12)}
    g, f = rate["gains"], force["gains"]
    return CalibratedSet(
        name, values, RateGains(kp=rounded(g["kp"]), kv=rounded(g["kv"])),
        ForceGains(Kp=tuple(rounded(k) for k in f["Kp"]), Kv=tuple(rounded(k) for k in f["Kv"]),
                   kf=rounded(f["kf"])),
        int(rate["rung"]), int(force["rung"]), note)


def apply_result(result: Mapping[str, object]) -> None:
    """Write both calibrated sets (studies/paper_set.json) and regenerate the scenario sources."""
    import subprocess
    import sys

    ro = result["rate_only"]
    note = (f"calibrated on both figures: {KNOBS['rate']} on the rate figure, {KNOBS['force']} on the "
            "force figure")
    sets = {"joint": shipped_set("joint", result["point"], result["rate"], result["force"], note),
            "rate_only": shipped_set("rate_only", ro["point"], ro["rate"], ro["force"],
                                     f"{KNOBS['rate']} alone, on the rate figure")}
    write_sets(sets)
    subprocess.run([sys.executable, str(REPO_ROOT / "ssp" / "generate.py")], check=True)


def _s(v: float, digits: int = 3) -> str:
    return f"{v:.{digits}f} s" if math.isfinite(v) else "not settled"


def _ms(v: float) -> str:
    return f"{1e3 * v:+.1f} ms" if math.isfinite(v) else "-"


def _imp(rate: float, force: float) -> str:
    return f"{100 * (1 - force / rate):.0f} % (ratio {force / rate:.2f})"


def readme_section(data: Mapping[str, object]) -> str:
    """The README's paper calibration table and its generated notes, from the saved results."""
    t = data["targets"]
    cols = [("paper", t["rate"], t["force"], "")]
    r6 = data["reference_6db"]
    cols.append(("reference set, 6 dB tuning", r6["rate"]["settling_time"], r6["force"]["settling_time"], ""))
    for key, label, force_note in (("reference_rule", "reference set, paper's rule", ""),
                                   ("rate_only", "rate-only set (c), paper's rule", " (prediction)")):
        cols.append((label, data[key]["rate"]["figure"], data[key]["force"]["figure"], force_note))
    region = data.get("rate_only_region")
    joint = ("joint set, paper's rule", data["rate"]["figure"], data["force"]["figure"], "")
    header = "| | " + " | ".join(c[0] for c in cols)
    rate_row = ('| rate scheme, "final position obtained" (2 % settling) | '
                + " | ".join(_s(c[1]) for c in cols))
    force_row = ('| force scheme, "final z-position reached" (2 % settling, no feed-forward) | '
                 + " | ".join(_s(c[2]) + c[3] for c in cols))
    imp_row = (f"| improvement | {100 * PAPER_IMPROVEMENT:.0f} % (ratio {t['force'] / t['rate']:.2f}) | "
               + " | ".join(_imp(c[1], c[2]) for c in cols[1:]))
    n_cols = len(cols) + 1
    if region:
        header += f" | rate-only region, paper's rule ({region['sets']} sets)"
        rate_row += f" | {region['rate'][0]:.3f} .. {region['rate'][1]:.3f} s (the target)"
        force_row += f" | {region['force'][0]:.3f} .. {region['force'][1]:.3f} s (prediction)"
        imp_row += f" | {100 * region['improvement'][0]:.0f} .. {100 * region['improvement'][1]:.0f} %"
        n_cols += 1
    header += f" | {joint[0]} |"
    rate_row += f" | {_s(joint[1])} |"
    force_row += f" | {_s(joint[2])} |"
    imp_row += f" | {_imp(joint[1], joint[2])} |"
    lines = [header, "|" + "---|" * (n_cols + 1), rate_row, force_row, imp_row, ""]
    p, ref = data["point"], data["reference"]
    moved = [f"{k} = {p[k]:.3g} {BY_NAME[k].unit} (reference {ref[k]:.3g})" for k in KNOBS.values()]
    r, f, ff = data["rate"], data["force"], data["force_ff"]
    st = data["step"]
    lines.append(
        f"* **Joint set** (`studies/paper_set.json`, the `paper_*` archives): {'; '.join(moved)}; the "
        f"rest of the reference set. Rungs of the rule at the archives' steps ({st['rate']:.3g} / "
        f"{st['force']:.3g} s): rate {r['rung']} (linear {r['linear_rung']}; speed ratio "
        f"{r['growth_at_rung']:.2f}, next rung {r['growth_next']:.2f}), force {f['rung']} (linear "
        f"{f['linear_rung']}; {f['growth_at_rung']:.2f}, next rung {f['growth_next']:.2f}). With gravity "
        f"feed-forward the force scheme settles in {_s(ff['settling_time'])}.")
    for entry in data["history"]:
        if entry["iteration"] != 0:
            continue
        o = BY_NAME[entry["parameter"]]
        seen: dict[float, float] = {}
        for value, figure in entry["tried"]:
            seen.setdefault(value, figure)
        tries = ", ".join(f"{v:.3g} -> {_s(fig, 4)}" for v, fig in seen.items())
        lines.append(f"* **Root find, {entry['scheme']} figure on {entry['parameter']}** ({o.unit}; linear "
                     f"screen {entry['linear']:.4g}): {tries}.")
    h = data["half_step"]
    spread = {k: 100 * (h[k]["settling_time"] / data[k]["figure"] - 1) for k in h}
    lines.append(
        f"* **Half the step** ({h['rate']['step']:.3g} / {h['force']['step']:.3g} s, the same gains): rate "
        f"{_s(h['rate']['settling_time'], 4)} ({spread['rate']:+.1f} %), force "
        f"{_s(h['force']['settling_time'], 4)} ({spread['force']:+.1f} %).")
    for a in data["alternatives"]:
        o = BY_NAME[a["parameter"]]
        verdict = "reaches it" if a["reached"] else "does not reach it inside its range"
        lines.append(
            f"* **{a['parameter']} instead of {KNOBS['force']}** for the force figure (range "
            f"{o.low:.3g} .. {o.high:.3g} {o.unit}): the closest is {_s(a['force'], 4)} at {a['value']:.3g} "
            f"{o.unit} (rate figure there {_s(a['rate'])}): it {verdict}.")
    if "sensitivity" in data:
        pins = data["pinned_by"]
        lines += ["", f"Identifiability at the joint set: d figure / d log p by central differences of "
                  f"the co-simulation (p x {SENSITIVITY_FACTOR} and p / {SENSITIVITY_FACTOR}; the gains held "
                  f"at the same fraction of the linear edge of stability as at the joint set). Largest "
                  f"relative sensitivities: rate figure {', '.join(pins['rate'])}; force figure "
                  f"{', '.join(pins['force'])}.", "",
                  "The last two columns: the rule itself (the perturbed point's linear proposal at the "
                  "calibrated rung), whose proposal grid jumps; a dash where a perturbed run no longer "
                  "decays at that rung.", "",
                  "| parameter | joint set | d rate / d log p | relative | d force / d log p | relative "
                  "| rule: d rate / d log p | rule: d force / d log p |",
                  "|---|---|---|---|---|---|---|---|"]
        for row in data["sensitivity"]:
            lines.append(f"| {row['parameter']} | {row['value']:.3g} {row['unit']} | "
                         f"{1e3 * row['d_rate']:+.1f} ms | {100 * row['d_rate_rel']:+.0f} % | "
                         f"{1e3 * row['d_force']:+.1f} ms | {100 * row['d_force_rel']:+.0f} % | "
                         f"{_ms(row.get('d_rate_rule', math.nan))} | "
                         f"{_ms(row.get('d_force_rule', math.nan))} |")
    return "\n".join(lines) + "\n"


def with_section(text: str, section: str, source: str) -> str:
    """`text` with the generated paper calibration section replaced (ValueError without markers)."""
    start, end = text.find(BEGIN.split("{")[0]), text.find(END)
    if start < 0 or end < start:
        raise ValueError("README has no PAPER CALIBRATION markers")
    return text[:start] + BEGIN.format(source=source) + "\n" + section + text[end:]


def readme_part(text: str) -> str:
    """The generated section of `text` (without its markers)."""
    start, end = text.find(BEGIN.split("{")[0]), text.find(END)
    if start < 0 or end < start:
        raise ValueError("README has no PAPER CALIBRATION markers")
    return text[text.index("\n", start) + 1:end]


def saved_subset(result: Mapping[str, object]) -> dict[str, object]:
    """What the README needs of a study's result (the saved JSON)."""
    keep = ("targets", "tolerance", "knobs", "step", "reference", "point", "rate", "force", "force_ff",
            "half_step", "alternatives", "rate_only", "reference_rule", "reference_6db", "rate_only_region",
            "sensitivity", "pinned_by", "history")
    return {k: result[k] for k in keep if k in result}


def overrides(name: str, scheme: str) -> list[str]:
    """`--set` values that make the paper archive of `scheme` (rate: paper_step_rate; force:
    paper_step_force, paper_step_force_ff) run the calibrated set `name` of studies/paper_set.json."""
    from studies.paper_set import JOINT, SETS

    s = SETS[name]
    return (fmu_sets(s.parameters(), base=JOINT.parameters())
            + gain_sets(s.rate_gains if scheme == "rate" else s.force_gains))


def main_joint(args, targets: Sequence[str]) -> int:
    """`python -m studies.calibration --targets rate,force [--apply] | --update-readme`."""
    if args.print_sets:
        for scheme, archive in PAPER_ARCHIVE.items():
            print(f"# {archive}{', paper_step_force_ff' if scheme == 'force' else ''}: set {args.print_sets}")
            print(" ".join(f"--set {v}" for v in overrides(args.print_sets, scheme)))
        return 0
    if not args.update_readme:
        if sorted(targets) != ["force", "rate"]:
            raise SystemExit(f"calibration: --targets must be rate or rate,force (got {','.join(targets)})")
        result = run_joint(args.out, with_sensitivity=not args.no_sensitivity)
        print(format_summary(result))
        SAVED.write_text(json.dumps(saved_subset(result), indent=1, allow_nan=True) + "\n")
        print(f"saved {SAVED.relative_to(REPO_ROOT)}")
        if args.apply:
            apply_result(result)
            print("wrote studies/paper_set.json and ssp/; run `make build` for the archives")
        return 0
    data = json.loads(SAVED.read_text())
    text = README.read_text()
    new = with_section(text, readme_section(data), str(SAVED.relative_to(REPO_ROOT)))
    README.write_text(new)
    print(f"README.md: paper calibration {'rewritten' if new != text else 'unchanged'}")
    return 0
