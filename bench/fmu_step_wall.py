"""Wall time per co-simulation step of whole scenarios, two builds of the FMUs A/B in one process.

    .venv/bin/python bench/fmu_step_wall.py --vs OLD/build/ssp build/ssp [--scenarios step_force ...]

Each scenario of both SSP folders is run alternately `--rounds` times with `harness.run.run_scenario`
(default step and recording, no progress bar); printed: the run's own wall time (`RunResult.wall_time`)
per step, min and median, in microseconds. Both builds bundle their own FMU code under FMU-unique
package names, so one process (one master, one numba cache) runs both: the difference is the FMUs'.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from harness.run import RunOptions, run_scenario  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vs", type=Path, nargs=2, metavar=("OLD", "NEW"), required=True)
    ap.add_argument("--scenarios", nargs="+", default=["step_force", "step_rate"])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--algorithm", default="gauss-seidel")
    args = ap.parse_args(argv)
    walls: dict[tuple[str, int], list[float]] = {}
    with tempfile.TemporaryDirectory(prefix="fmu_step_wall_") as tmp:
        for _ in range(args.rounds):
            for scenario in args.scenarios:
                for k, folder in enumerate(args.vs):
                    out = Path(tmp) / f"{scenario}_{k}.csv"
                    out.unlink(missing_ok=True)
                    options = RunOptions(algorithm=args.algorithm, output=out, progress=False)
                    result = run_scenario(folder / f"{scenario}.ssp", options)
                    walls.setdefault((scenario, k), []).append(result.wall_time / result.steps_done * 1e6)
    print(f"us per step ({args.algorithm}), min / median of {args.rounds} runs")
    for k, folder in enumerate(args.vs):
        print(f"  [{k}] {folder}")
    for scenario in args.scenarios:
        for k in range(len(args.vs)):
            w = walls[(scenario, k)]
            print(f"{scenario:<16} [{k}] {min(w):8.1f} / {statistics.median(w):8.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
