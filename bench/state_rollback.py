"""The cost of the adaptive master's rollback: fmi2GetFMUstate / fmi2SetFMUstate per FMU.

    python bench/state_rollback.py [ARCHIVE] [--repeat N] [--json F]

Instantiates and initialises the archive's components (default build/ssp/step_force.ssp) as
`harness run` does, runs 50 base steps, then per component times N state saves (into the one
reused slot, `FmuSlave.save_state`) and N restores, and N doSteps of the base step (each from the
saved state, restored after), all in this process. Prints per component (and per model type) the
microseconds per call and the ratio of a save + restore to a doStep: what one rejected step's
rollback costs against the step itself.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from harness.coupling import make_coupling, resolve_coupling  # noqa: E402
from harness.fmu import FmuSlave  # noqa: E402
from harness.master import ALGORITHMS, Execution  # noqa: E402
from harness.run import RunOptions, prepare  # noqa: E402


def measure(archive: Path, repeat: int) -> list[dict]:
    with tempfile.TemporaryDirectory(prefix="rollback_") as tmp:
        prep = prepare(archive, Path(tmp), RunOptions())
        slaves = []
        for comp in prep.scenario.components.values():
            unzipdir, model = prep.loaded.unzipdirs[comp.source], prep.loaded.models[comp.source]
            slaves.append(FmuSlave(comp.name, unzipdir, model))
        for s in slaves:
            for name, value in prep.parameters.get(s.name, []):
                s.set_value(name, value)
        algorithm = ALGORITHMS["gauss-seidel"](make_coupling(resolve_coupling("auto", "gauss-seidel")))
        ex = Execution(slaves, prep.connections, prep.step, prep.start, algorithm, prep.decimation)
        rows = []
        try:
            ex.initialize(prep.stop)
            ex.run(50)
            t, h = ex.time(ex.k), prep.step
            for s in slaves:
                s.save_state()
                t0 = time.perf_counter()
                for _ in range(repeat):
                    s.save_state()
                save = (time.perf_counter() - t0) / repeat
                t0 = time.perf_counter()
                for _ in range(repeat):
                    s.restore_state()
                restore = (time.perf_counter() - t0) / repeat
                step = 0.0
                for _ in range(repeat):
                    t0 = time.perf_counter()
                    s.do_step(t, h)
                    step += time.perf_counter() - t0
                    s.restore_state()
                step /= repeat
                rows.append({"component": s.name, "model": s.model.model_name, "save_us": 1e6 * save,
                             "restore_us": 1e6 * restore, "do_step_us": 1e6 * step})
        finally:
            ex.terminate()
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("archive", nargs="?", type=Path, default=REPO / "build/ssp/step_force.ssp")
    parser.add_argument("--repeat", type=int, default=200)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    rows = measure(args.archive, args.repeat)
    print(f"{'component':12s} {'model':18s} {'save us':>9s} {'restore us':>11s} {'doStep us':>10s} "
          f"{'(save+restore)/doStep':>22s}")
    for r in rows:
        ratio = (r["save_us"] + r["restore_us"]) / r["do_step_us"]
        print(f"{r['component']:12s} {r['model']:18s} {r['save_us']:9.1f} {r['restore_us']:11.1f} "
              f"{r['do_step_us']:10.1f} {ratio:22.2f}")
    total = {k: sum(r[k] for r in rows) for k in ("save_us", "restore_us", "do_step_us")}
    print(f"{'all':31s} {total['save_us']:9.1f} {total['restore_us']:11.1f} {total['do_step_us']:10.1f} "
          f"{(total['save_us'] + total['restore_us']) / total['do_step_us']:22.2f}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"archive": str(args.archive), "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
