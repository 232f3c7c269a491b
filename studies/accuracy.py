"""Co-simulation error against the communication step, measured against the monolithic reference.

    python -m studies.accuracy [--archives build/ssp] [--out build/results] [--steps 1e-4 2e-4 ...]
                               [--scenarios step_force ...] [--algorithms jacobi ...] [--quick]
                               [--couplings zoh midpoint ...] [--feedthrough resolve off]

For each scenario (the paper's move) and master algorithm, every step h is run through
`harness.run.run_scenario` (recording platform.x, y, z at every step) and compared at every
communication point with the monolithic solution (dense output): max_t |q_cosim(t) - q_mono(t)|
for q = x, y, z. Writes <out>/accuracy.csv and <out>/accuracy.png, prints the table and the largest
step whose z error stays under the tolerance (1 % of the 2 mm step = 20 um) for that step and every
smaller one, with the wall time of that run (accuracy per wall second). `--couplings` adds the input
coupling (`harness.coupling`) as a dimension: every (scenario, algorithm, coupling, step) is run;
`--feedthrough` the master's feed-through resolution (`harness.master.algorithms`; `off` is plain
Jacobi, as libcosim and Ecos run it).

step_rate is run to 0.6 s instead of its 2.5 s stop time: its error peaks ~10 ms after the move
(t = 0.1 s) and never grows again while it settles (checked against the full 2.5 s at 1e-4 s).
"""

from __future__ import annotations

import argparse
import csv
import math
import shutil
import sys
import tempfile
import time as _time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmus.common.vocabulary import POSE
from harness.errors import HarnessError
from harness.master import (
    COUPLINGS,
    DEFAULT_COUPLING,
    DEFAULT_FEEDTHROUGH,
    FEEDTHROUGH_MODES,
    resolve_coupling,
)
from harness.results import read_csv
from harness.run import RunOptions, run_scenario
from studies.monolithic import MonolithicModel, MonolithicResult
from studies.scenario_values import read_system

STEPS = (1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3)
ALGORITHMS = ("gauss-seidel", "jacobi")
SCENARIOS = ("step_rate", "step_force", "step_force_ff")
#: stop time of the study per scenario (s); None = the archive's
STUDY_STOP = {"step_rate": 0.6, "step_force": None, "step_force_ff": None}
#: 1 % of the paper's 2 mm move
Z_TOLERANCE = 20e-6
AXES = POSE[:3]  # the positions x, y, z


@dataclass(frozen=True)
class AccuracyRow:
    """One co-simulation run compared with the reference."""

    scenario: str
    algorithm: str
    step: float
    stop_time: float
    err_x: float  # m: max |x_cosim - x_mono|
    err_y: float
    err_z: float
    wall_time: float  # s of the co-simulation run
    status: str  # "ok" or the failure
    coupling: str = DEFAULT_COUPLING
    feedthrough: str = DEFAULT_FEEDTHROUGH

    @property
    def variant(self) -> str:
        """The coupling, and the feed-through mode when it is not the default."""
        if self.feedthrough == DEFAULT_FEEDTHROUGH:
            return self.coupling
        return f"{self.coupling}, feed-through {self.feedthrough}"

    @property
    def case(self) -> tuple[str, str, str]:
        """(scenario, algorithm, variant)."""
        return (self.scenario, self.algorithm, self.variant)

    @property
    def steps(self) -> int:
        return int(round(self.stop_time / self.step))


def cosim_error(
    archive: Path | str,
    reference: MonolithicResult,
    step: float,
    algorithm: str = "gauss-seidel",
    stop_time: float | None = None,
    sets: Sequence[str] = (),
    scenario: str | None = None,
    coupling: str = DEFAULT_COUPLING,
    feedthrough: str = DEFAULT_FEEDTHROUGH,
) -> AccuracyRow:
    """Run `archive` at `step` with `algorithm` and compare platform x, y, z with `reference`.

    A failed run (a component refusing a step, e.g. Jacobi going unstable) gives infinite errors
    and its message as `status`.
    """
    archive = Path(archive)
    name = scenario or archive.name.removesuffix(".ssp")
    stop = float(stop_time if stop_time is not None else reference.time[-1])
    coupling = resolve_coupling(coupling, algorithm)  # the rows name the coupling that ran
    with tempfile.TemporaryDirectory(prefix="accuracy_") as tmp:
        out = Path(tmp) / "run.csv"
        options = RunOptions(
            stop_time=stop,
            step=step,
            algorithm=algorithm,
            coupling=coupling,
            feedthrough=feedthrough,
            output=out,
            progress=False,
            variables=[f"{reference.model.spec.platform}.{a}" for a in AXES],
            sets=tuple(sets),
        )
        wall0 = _time.perf_counter()
        status = "ok"
        try:
            run_scenario(archive, options)
        except HarnessError as err:
            status = f"failed: {str(err).splitlines()[0][:120]}"
        wall = _time.perf_counter() - wall0
        if status != "ok" or not out.exists():
            inf = math.inf
            return AccuracyRow(name, algorithm, step, stop, inf, inf, inf, wall, status, coupling,
                               feedthrough)
        cols = read_csv(out)
    names = list(cols)
    t, q = cols["time"], np.column_stack([cols[n] for n in names[1:4]])
    ref = reference.state(t)[:, :3]
    with np.errstate(invalid="ignore"):
        err = np.abs(q - ref).max(axis=0)
    if not np.all(np.isfinite(err)):
        err = np.full(3, math.inf)
        status = "non-finite result"
    return AccuracyRow(name, algorithm, step, stop, *map(float, err), wall, status, coupling, feedthrough)


def largest_step_within(
    rows: Iterable[AccuracyRow], tol: float = Z_TOLERANCE
) -> dict[tuple[str, str], float]:
    """(scenario, algorithm) -> the largest step h whose z error, and that of every smaller step
    run, stays under `tol` (NaN when even the smallest step run misses it). With several couplings
    (or feed-through modes) the key is (scenario, algorithm, variant)."""
    return {key: row.step if row else math.nan for key, row in best_rows(rows, tol).items()}


def best_rows(rows: Iterable[AccuracyRow], tol: float = Z_TOLERANCE) -> dict[tuple, AccuracyRow | None]:
    """Per case, the run at the largest step within `tol` (every smaller step too), or None."""
    rows = list(rows)
    several = len({r.variant for r in rows}) > 1
    groups: dict[tuple, list[AccuracyRow]] = {}
    for r in rows:
        groups.setdefault(r.case if several else r.case[:2], []).append(r)
    out: dict[tuple, AccuracyRow | None] = {}
    for key, rs in groups.items():
        best = None
        for r in sorted(rs, key=lambda r: r.step):
            if not r.err_z < tol:
                break
            best = r
        out[key] = best
    return out


def run_study(
    archives: Path,
    scenarios: Sequence[str] = SCENARIOS,
    algorithms: Sequence[str] = ALGORITHMS,
    steps: Sequence[float] = STEPS,
    stop_times: dict[str, float | None] | None = None,
    max_steps: int | None = None,
    log=print,
    couplings: Sequence[str] = (DEFAULT_COUPLING,),
    feedthroughs: Sequence[str] = (DEFAULT_FEEDTHROUGH,),
) -> tuple[list[AccuracyRow], dict[str, MonolithicResult]]:
    """Every (scenario, algorithm, step) run; runs longer than `max_steps` steps are skipped."""
    stop_times = {**STUDY_STOP, **(stop_times or {})}
    rows: list[AccuracyRow] = []
    refs: dict[str, MonolithicResult] = {}
    with tempfile.TemporaryDirectory(prefix="accuracy_archives_") as snap:
        for name in scenarios:  # a snapshot: a rebuild during the study cannot mix two versions
            shutil.copy2(archives / f"{name}.ssp", Path(snap) / f"{name}.ssp")
        variants = [(c, f) for c in couplings for f in feedthroughs]
        _study(Path(snap), scenarios, algorithms, steps, stop_times, max_steps, log, rows, refs, variants)
    return rows, refs


def _study(archives, scenarios, algorithms, steps, stop_times, max_steps, log, rows, refs, variants) -> None:
    for name in scenarios:
        archive = archives / f"{name}.ssp"
        model = MonolithicModel(read_system(archive))
        stop = stop_times.get(name) or model.spec.stop_time
        ref = model.simulate(stop, interval=1e-4)
        refs[name] = ref
        log(f"{name}: monolithic reference to {stop:g} s in {ref.wall_time:.1f} s "
            f"({ref.n_steps} Radau steps, {ref.n_rhs} RHS evaluations)")
        for alg in algorithms:
            for coupling, feedthrough in variants:
                label = coupling if feedthrough == DEFAULT_FEEDTHROUGH else f"{coupling}/{feedthrough}"
                for h in sorted(steps):
                    n = int(round(stop / h))
                    if max_steps is not None and n > max_steps:
                        log(f"  {alg:12s} {label:17s} h={h:.0e}: skipped ({n} steps > {max_steps})")
                        continue
                    row = cosim_error(archive, ref, h, alg, stop, scenario=name, coupling=coupling,
                                      feedthrough=feedthrough)
                    rows.append(row)
                    log(f"  {alg:12s} {label:17s} h={h:.0e}: max|dz| {row.err_z * 1e6:10.4g} um, max|dx| "
                        f"{row.err_x * 1e6:9.3g} um, max|dy| {row.err_y * 1e6:9.3g} um  "
                        f"({row.wall_time:.1f} s wall{'' if row.status == 'ok' else ', ' + row.status})")


def write_csv(rows: Sequence[AccuracyRow], path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["scenario", "algorithm", "step_s", "stop_time_s", "max_err_x_m", "max_err_y_m",
                    "max_err_z_m", "cosim_wall_s", "status", "coupling", "feedthrough"])
        for r in rows:
            w.writerow([r.scenario, r.algorithm, repr(r.step), repr(r.stop_time), repr(r.err_x),
                        repr(r.err_y), repr(r.err_z), f"{r.wall_time:.3f}", r.status, r.coupling,
                        r.feedthrough])
    return path


def _case_key(rows: Sequence[AccuracyRow]):
    """The grouping of the rows: (scenario, algorithm), with the variant when several were run."""
    several = len({r.variant for r in rows}) > 1
    return (lambda r: r.case) if several else (lambda r: r.case[:2])


def _label(key: tuple) -> str:
    s, a = key[:2]
    return f"{s[:13]:>13} {a[:5]:>5}" + (f" {key[2][:12]:>12}" if len(key) > 2 else "")


def format_table(rows: Sequence[AccuracyRow], tol: float = Z_TOLERANCE) -> str:
    """The z error (um) per step (rows) and scenario/algorithm[/coupling] (columns), then x, y, and the
    verdict (with the wall time of the verdict's run)."""
    key_of = _case_key(rows)
    keys = list(dict.fromkeys(key_of(r) for r in rows))
    steps = sorted({r.step for r in rows})
    by = {(*key_of(r), r.step): r for r in rows}
    width = max(len(_label(k)) for k in keys) if keys else 19
    lines = []
    for label, attr in (("max |z_cosim - z_mono| (um)", "err_z"), ("max |x| (um)", "err_x"),
                        ("max |y| (um)", "err_y")):
        lines.append(label)
        lines.append(f"{'h (s)':>8} | " + " | ".join(_label(k) for k in keys))
        for h in steps:
            cells = []
            for key in keys:
                r = by.get((*key, h))
                v = "-" if r is None else ("fail" if not math.isfinite(getattr(r, attr)) else
                                           f"{getattr(r, attr) * 1e6:.4g}")
                cells.append(f"{v:>{width}}")
            lines.append(f"{h:>8.0e} | " + " | ".join(cells))
        lines.append("")
    best = best_rows(rows, tol)
    lines.append(f"largest step with max |dz| < {tol * 1e6:g} um (and every smaller step):")
    for key, r in best.items():
        s, a = key[:2]
        c = f" {key[2]:17s}" if len(key) > 2 else ""
        verdict = "none" if r is None else f"{r.step:g} s ({r.err_z * 1e6:.3g} um, {r.wall_time:.1f} s wall)"
        lines.append(f"  {s:14s} {a:12s}{c} {verdict}")
    return "\n".join(lines)


def plot(rows: Sequence[AccuracyRow], path: Path, tol: float = Z_TOLERANCE) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    key_of = _case_key(rows)
    keys = list(dict.fromkeys(key_of(r) for r in rows))
    fig, ax = plt.subplots(figsize=(7.5, 5))
    for key in keys:
        rs = sorted((r for r in rows if key_of(r) == key and math.isfinite(r.err_z)), key=lambda r: r.step)
        if rs:
            ax.loglog([r.step for r in rs], [r.err_z for r in rs],
                      "o-" if key[1] == "gauss-seidel" else "s--", label=", ".join(key))
    steps = sorted({r.step for r in rows})
    if steps:
        ref = next((r for r in sorted(rows, key=lambda r: r.step) if math.isfinite(r.err_z)), None)
        if ref is not None:
            h = np.array(steps)
            ax.loglog(h, 0.3 * ref.err_z * h / ref.step, ":", color="gray", label="first order (slope 1)")
    ax.axhline(tol, color="red", lw=0.8, label=f"{tol * 1e6:g} um = 1 % of the 2 mm move")
    ax.set_xlabel("communication step h (s)")
    ax.set_ylabel("max |z_cosim - z_monolithic| (m)")
    ax.set_title("Co-simulation error against the monolithic Radau reference")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--archives", type=Path, default=Path("build/ssp"))
    parser.add_argument("--out", type=Path, default=Path("build/results"))
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    parser.add_argument("--algorithms", nargs="+", default=list(ALGORITHMS), choices=ALGORITHMS)
    parser.add_argument("--steps", nargs="+", type=float, default=list(STEPS))
    parser.add_argument("--max-steps", type=int, default=None,
                        help="skip runs with more communication steps than this")
    parser.add_argument("--rate-stop-time", type=float, default=STUDY_STOP["step_rate"],
                        help="stop time of step_rate in the study (s)")
    parser.add_argument("--quick", action="store_true", help="steps >= 1e-4 s only")
    parser.add_argument("--couplings", nargs="+", default=[DEFAULT_COUPLING], choices=COUPLINGS,
                        help="input couplings to compare (harness.coupling)")
    parser.add_argument("--feedthrough", nargs="+", default=[DEFAULT_FEEDTHROUGH], choices=FEEDTHROUGH_MODES,
                        help="feed-through resolution modes to compare (harness.master.algorithms)")
    args = parser.parse_args(argv)
    steps = [h for h in args.steps if h >= 1e-4] if args.quick else args.steps
    t0 = _time.perf_counter()
    rows, _ = run_study(args.archives, args.scenarios, args.algorithms, steps,
                        {"step_rate": args.rate_stop_time}, args.max_steps, couplings=args.couplings,
                        feedthroughs=args.feedthrough)
    csv_path = write_csv(rows, args.out / "accuracy.csv")
    png = plot(rows, args.out / "accuracy.png")
    print()
    print(format_table(rows))
    print(f"\nwrote {csv_path} and {png} ({_time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
