"""One tuning procedure for both schemes, starting from the linearised analysis.

    .venv/bin/python -m studies.tuning            # writes build/results/tuning.csv, prints the table

Procedure (the same for the rate and the force scheme):

1. Start from the gains the linearised analysis proposes (fmus/controllers/gains.py, chosen by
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

from fmus.controllers.force_control import ForceGains
from fmus.controllers.gains import (
    DEFAULT_FORCE_GAINS,
    DEFAULT_RATE_GAINS,
    FORCE_TUNING_SCALE,
    RATE_TUNING_SCALE,
)
from fmus.controllers.linear_analysis import gain_margin, linear_model
from fmus.controllers.rate_control import RateGains
from fmus.controllers.tables import AXES
from harness.build import scenario_path
from harness.run import RunOptions, run_scenario

SCALES = (0.5, 0.5 * math.sqrt(2), 1.0, math.sqrt(2), 2.0)
MARGIN = 2.0  # the gains must tolerate another factor 2 (6 dB) before the linear loop is unstable
MAX_OVERSHOOT = 0.10
SCENARIO = {"rate": "step_rate", "force": "step_force_ff"}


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


def proposal(scheme: str) -> RateGains | ForceGains:
    """The linearised analysis' proposal: the shipped defaults divided by the tuning scale they carry
    (a test checks that the defaults are the rounded proposals times that scale)."""
    if scheme == "rate":
        g, s = DEFAULT_RATE_GAINS, RATE_TUNING_SCALE
        return RateGains(g.kp / s, g.kv / s, g.rated_current)
    g, s = DEFAULT_FORCE_GAINS, FORCE_TUNING_SCALE
    return ForceGains(tuple(k / s for k in g.Kp), tuple(k / s for k in g.Kv), g.kf / s, g.xs_max)


def scaled_sets(scheme: str, scale: float) -> list[str]:
    """`--set` overrides of the controller for the proposed gains times `scale`."""
    g = proposal(scheme)
    if isinstance(g, RateGains):
        return [f"controller.kp={g.kp * scale!r}", f"controller.kv={g.kv * scale!r}"]
    sets = [f"controller.kf={g.kf * scale!r}"]
    for k, axis in enumerate(AXES):
        sets += [f"controller.Kp_{axis}={g.Kp[k] * scale!r}", f"controller.Kv_{axis}={g.Kv[k] * scale!r}"]
    return sets


def base_margin(scheme: str) -> float:
    """The linear gain margin of the proposal."""
    return gain_margin(linear_model(), scheme, proposal(scheme))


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
                       variables=["platform.x", "platform.y", "platform.z", "setpoint.*_d"],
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
    for scheme in ("rate", "force"):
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
