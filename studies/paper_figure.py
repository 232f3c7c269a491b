"""The calibrated scenarios in the manner of the paper's Figs. 5-10: x, y, z of each scheme on one
time axis, and the metrics table (2 % and 5 % settling, first time at 98 % of the move).

    .venv/bin/python -m studies.paper_figure      # docs/figures/paper_calibrated.png, build/results/paper/
"""

from __future__ import annotations

import argparse
import shutil
from collections.abc import Sequence
from pathlib import Path

from buildtools.build import REPO_ROOT, scenario_path
from studies.compare import compare, format_table

SCENARIOS = ("paper_step_rate", "paper_step_force", "paper_step_force_ff")
STOP_TIME = 0.4  # s: both schemes settled; one time axis for all
FIGURE = REPO_ROOT / "docs" / "figures" / "paper_calibrated.png"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", type=Path, default=Path("build/results/paper"))
    parser.add_argument("--figure", type=Path, default=FIGURE)
    args = parser.parse_args(argv)
    archives = [scenario_path(s) for s in SCENARIOS]
    results = compare(archives, args.out_dir, stop_time=STOP_TIME, progress=False)
    print(format_table(results), end="")
    for r in results:
        s = r.metrics.step
        print(f"{r.name}: settling 2 % {s.settling_time:.4g} s, 5 % {s.settling_time_5:.4g} s, "
              f"first at 98 % of the move {s.time_to_98:.4g} s")
    args.figure.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(args.out_dir / "comparison.png", args.figure)
    print(f"wrote {args.figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
