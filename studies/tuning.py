"""Two tuning procedures, each the same for both schemes, starting from the linearised analysis.

    .venv/bin/python -m studies.tuning            # writes build/results/tuning.csv, prints the table

**The paper's rule** ("If the gains are increased any further, the system will become unstable";
`edge_rung`, `growth_ratio`, used by `python -m studies.calibration`): start from the linear
proposal, raise the whole gain set on the same sqrt(2) ladder and keep the highest rung below the
first one on which the co-simulation is unstable. The linear gain margin M of the proposal says
where to look (rung k* = the highest with sqrt(2)^k < M); the co-simulation then checks k* (must
decay) and k* + 1 (must grow), and moves down or up a rung while it disagrees. A rung is stable
when the platform's speed decays over the run's last two windows (`growth_ratio` < 1) and z settles
within the run (a finite 2 % settling time): a run that saturates into a bounded oscillation, or
drifts off, has a speed envelope that does not grow, yet it is not stable.

`python -m studies.calibration` applies the rule (its row `reference` is the reference set under
it); `python -m studies.tuning` below runs the 6 dB variant.

**The 6 dB variant** (today's defaults), procedure:

1. Start from the gains the linearised analysis proposes (fmus/controllers/design/gains.py, chosen by
   `propose_rate_gains` / `propose_force_gains`).
2. Scale the whole gain set (rate: kp, kv; force: Kp, Kv, kf) by s in a sqrt(2) ladder
   0.5 .. 2.
3. Keep the scales with a stability margin: the linear closed loop must stay stable with the gains
   raised by another factor 2 (6 dB gain margin, `linear_analysis.gain_margin(...) >= 2 s`).
4. Co-simulate the paper's move at each kept scale; among the runs with overshoot <= 10 % pick the
   fastest 2 % settling time.

The defaults ship the gains the procedure picks; the paper's numbers play no part.
"""

from __future__ import annotations

import argparse
import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from buildtools.build import scenario_path
from fmus.common.schemes import SCHEMES, Scheme
from fmus.common.vocabulary import CONTROLLER, PLATFORM, SETPOINT, TWIST, column
from fmus.common.vocabulary import POSE as AXES
from fmus.controllers.design.gains import (
    DEFAULT_FORCE_GAINS,
    DEFAULT_RATE_GAINS,
    FORCE_TUNING_SCALE,
    RATE_TUNING_SCALE,
)
from fmus.controllers.design.linear_analysis import gain_margin, linear_model_from_values, scaled_gains
from fmus.controllers.force_controller.force_control import ForceGains
from fmus.controllers.rate_controller.rate_control import RateGains
from harness.run import RunOptions, run_scenario

SCALES = (0.5, 0.5 * math.sqrt(2), 1.0, math.sqrt(2), 2.0)
MARGIN = 2.0  # the gains must tolerate another factor 2 (6 dB) before the linear loop is unstable
MAX_OVERSHOOT = 0.10
SCENARIO = {Scheme.RATE: "step_rate", Scheme.FORCE: "step_force_ff"}
LADDER = math.sqrt(2.0)  # one ladder for both procedures
#: recorded for the stability check of the paper's rule: the platform twist
TWIST_COLUMNS = tuple(column(PLATFORM, v) for v in TWIST)
ARM = 0.5  # m: angular velocity times the top joint radius, so both parts of the twist are m/s


@dataclass(frozen=True)
class Trial:
    """One scale of one scheme."""

    scheme: str
    scale: float
    margin: float  # remaining linear gain margin at this scale
    settling_time: float = math.nan
    overshoot: float = math.nan
    ran: bool = False

    @property
    def admissible(self) -> bool:
        return self.ran and self.overshoot <= MAX_OVERSHOOT and math.isfinite(self.settling_time)


#: the shipped gains of each scheme and the tuning scale they carry
SHIPPED = {Scheme.RATE: (DEFAULT_RATE_GAINS, RATE_TUNING_SCALE),
           Scheme.FORCE: (DEFAULT_FORCE_GAINS, FORCE_TUNING_SCALE)}


def proposal(scheme: Scheme | str) -> RateGains | ForceGains:
    """The linearised analysis' proposal: the shipped defaults divided by the tuning scale they carry
    (a test checks that the defaults are the rounded proposals times that scale)."""
    g, s = SHIPPED[Scheme.parse(scheme)]
    if isinstance(g, RateGains):
        return RateGains(g.kp / s, g.kv / s, g.rated_current)
    return ForceGains(tuple(k / s for k in g.Kp), tuple(k / s for k in g.Kv), g.kf / s, g.xs_max)


def scaled_sets(scheme: str, scale: float, gains: RateGains | ForceGains | None = None) -> list[str]:
    """`--set` overrides of the controller for the proposed gains (or `gains`) times `scale`."""
    return gain_sets(scaled_gains(proposal(scheme) if gains is None else gains, scale))


def gain_sets(g: RateGains | ForceGains) -> list[str]:
    """`--set` overrides of the controller for the gain set `g`."""
    if isinstance(g, RateGains):
        return [f"{column(CONTROLLER, 'kp')}={g.kp!r}", f"{column(CONTROLLER, 'kv')}={g.kv!r}"]
    sets = [f"{column(CONTROLLER, 'kf')}={g.kf!r}"]
    for k, axis in enumerate(AXES):
        sets += [f"{column(CONTROLLER, f'Kp_{axis}')}={g.Kp[k]!r}",
                 f"{column(CONTROLLER, f'Kv_{axis}')}={g.Kv[k]!r}"]
    return sets


def edge_rung(margin: float) -> int:
    """The highest ladder rung k (gains x sqrt(2)^k) that the linear loop tolerates: sqrt(2)^k < margin."""
    if not margin > 1.0:
        raise ValueError(f"the proposal must be stable (linear gain margin {margin} <= 1)")
    k = math.floor(math.log(margin) / math.log(LADDER))
    return k - 1 if LADDER**k >= margin else k


def growth_ratio(time: Sequence[float], columns: dict[str, Sequence[float]], window: float) -> float:
    """Stability of a co-simulated run from its last two windows of length `window` (s): the peak
    platform speed |v| + ARM |omega| over the last window over the peak in the one before.
    < 1: the motion decays (stable), > 1: it grows (unstable). Offsets (a sag) do not enter."""
    import numpy as np

    t = np.asarray(time, dtype=float)
    v = np.sqrt(sum(np.asarray(columns[c], dtype=float) ** 2 for c in TWIST_COLUMNS[:3]))
    w = np.sqrt(sum(np.asarray(columns[c], dtype=float) ** 2 for c in TWIST_COLUMNS[3:]))
    speed = v + ARM * w
    end = t[-1]
    late = speed[t > end - window]
    early = speed[(t > end - 2 * window) & (t <= end - window)]
    if not len(late) or not len(early):
        raise ValueError(f"the run is shorter than two windows of {window} s")
    return float(np.max(late) / np.max(early)) if np.max(early) > 0 else math.inf


def base_margin(scheme: str, archive: Path | None = None) -> float:
    """The linear gain margin of the proposal, for the system of the archive the study runs
    (default: the scheme's scenario): its parameter values, not the reference set."""
    from studies.scenario_values import read_system

    values = read_system(archive or scenario_path(SCENARIO[scheme])).values
    return gain_margin(linear_model_from_values(values), scheme, proposal(scheme))


def choose(trials: Sequence[Trial]) -> Trial | None:
    """The fastest-settling admissible trial."""
    ok = [t for t in trials if t.admissible]
    return min(ok, key=lambda t: t.settling_time) if ok else None


def tune(scheme: str, out_dir: Path, scales: Sequence[float] = SCALES) -> list[Trial]:
    """Run the procedure for one scheme; returns every trial (run or skipped for its margin)."""
    margin = base_margin(scheme)
    trials = []
    for s in scales:
        remaining = margin / s
        if remaining < MARGIN:
            trials.append(Trial(scheme, s, remaining))
            continue
        result = run_scenario(
            scenario_path(SCENARIO[scheme]),
            RunOptions(output=out_dir / f"tuning_{scheme}_{s:.3f}.csv", sets=scaled_sets(scheme, s),
                       variables=[*(column(PLATFORM, a) for a in AXES[:3]), column(SETPOINT, "*_d")],
                       interval=5e-4, progress=False),
        )
        m = result.metrics
        trials.append(Trial(scheme, s, remaining, m.step.settling_time, m.step.overshoot, True))
    return trials


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="tune both schemes by one procedure")
    parser.add_argument("--out-dir", type=Path, default=Path("build/results"))
    args = parser.parse_args(argv)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    print("| scheme | scale | gain margin left | settling (2%) s | overshoot % | chosen |")
    print("|---|---|---|---|---|---|")
    for scheme in SCHEMES:
        trials = tune(scheme, args.out_dir)
        best = choose(trials)
        for t in trials:
            mark = "yes" if t is best else ""
            settling = f"{t.settling_time:.4g}" if t.ran else "skipped (margin)"
            overshoot = f"{100 * t.overshoot:.3g}" if t.ran else "-"
            print(f"| {scheme} | {t.scale:.3g} | {t.margin:.3g} | {settling} | {overshoot} | {mark} |")
            rows.append({**t.__dict__, "chosen": t is best})
    with (args.out_dir / "tuning.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
