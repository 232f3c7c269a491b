"""Cost of the FMU state calls per FMU type: us per fmi2GetFMUstate / fmi2SetFMUstate / serialize /
deserialize, and the serialized state's size.

    .venv/bin/python bench/fmu_state.py [--fmus build/fmus] [--number 300] [--repeat 5]
    .venv/bin/python bench/fmu_state.py --vs OLD/build/fmus build/fmus    # A/B in one process

Per FMU, one instance (fmpy's FMU2Slave, as a Python host drives it) is initialised with its start
values and stepped `--steps` times, so the state is that of a running model. Then each call is timed
over `--number` calls (best of `--repeat` loops): `get` is fmi2GetFMUstate of a new state plus its
fmi2FreeFMUstate (what a host taking a state every step pays), `set` restores that state,
`serialize` is fmi2SerializedFMUstateSize + fmi2SerializeFMUstate, `deserialize` is
fmi2DeSerializeFMUstate plus fmi2FreeFMUstate. With `--vs A B` both folders are measured in the
same process and the ratios B/A printed.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

CALLS = ("get", "set", "serialize", "deserialize")


def _best(fn, number: int, repeat: int) -> float:
    """Microseconds per call of fn, best of `repeat` loops of `number` calls."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best * 1e6


def measure(fmu: Path, number: int, repeat: int, steps: int, work: Path) -> dict[str, float]:
    """us per call of each state call, and the serialized size (bytes), for one built FMU."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu))
    experiment = md.defaultExperiment
    h = float(experiment.stepSize) if experiment and experiment.stepSize else 1e-3
    unzipped = extract(str(fmu), unzipdir=str(work / f"{fmu.parent.name}_{fmu.stem}"))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=f"bench_{fmu.stem}")
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        for k in range(steps):
            slave.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        state = slave.getFMUstate()
        blob = slave.serializeFMUstate(state)

        def get() -> None:
            s = slave.getFMUstate()
            slave.freeFMUstate(s)

        def deserialize() -> None:
            s = slave.deSerializeFMUstate(blob)
            slave.freeFMUstate(s)

        result = {
            "get": _best(get, number, repeat),
            "set": _best(lambda: slave.setFMUstate(state), number, repeat),
            "serialize": _best(lambda: slave.serializeFMUstate(state), number, repeat),
            "deserialize": _best(deserialize, number, repeat),
            "bytes": float(len(blob)),
        }
        slave.freeFMUstate(state)
        slave.terminate()
    finally:
        slave.freeInstance()
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmus", type=Path, default=REPO / "build" / "fmus")
    parser.add_argument("--vs", nargs=2, type=Path, metavar=("A", "B"), help="two FMU folders, A/B")
    parser.add_argument("--number", type=int, default=300)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--steps", type=int, default=20)
    args = parser.parse_args(argv)
    folders = list(args.vs) if args.vs else [args.fmus]
    names = sorted(p.stem for p in folders[-1].glob("*.fmu"))
    work = Path(tempfile.mkdtemp(prefix="fmu_state_bench_"))
    try:
        table = {name: [measure(f / f"{name}.fmu", args.number, args.repeat, args.steps, work)
                        for f in folders] for name in names}
    finally:
        shutil.rmtree(work, ignore_errors=True)
    head = f"{'FMU':<18}" + "".join(f"{c + ' us':>15}" for c in CALLS) + f"{'bytes':>10}"
    for i, folder in enumerate(folders):
        print(f"{folder}:\n{head}")
        for name, rows in table.items():
            r = rows[i]
            print(f"{name:<18}" + "".join(f"{r[c]:>15.1f}" for c in CALLS) + f"{int(r['bytes']):>10}")
    if len(folders) == 2:
        print(f"ratio B/A ({folders[1]} / {folders[0]}):\n{head}")
        for name, (a, b) in table.items():
            print(f"{name:<18}" + "".join(f"{b[c] / a[c]:>15.2f}" for c in CALLS)
                  + f"{b['bytes'] / a['bytes']:>10.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
