"""The benchmark yardstick: cost of one round trip on a trivial pythonfmu FMU under fmpy.

A round trip is what a master does per FMU per communication step: set the inputs, doStep, get
the outputs. Every benchmark of the project reports its cost in yardstick round trips, so the
numbers are comparable across machines.

    from yardstick import build_yardstick, yardstick_round_trip_us   # with bench/ on sys.path

Run as a script it prints the yardstick cost.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

YARDSTICK_SCRIPT = Path(__file__).resolve().parent / "yardstick" / "yardstick_fmu.py"


def build_yardstick(dest_dir: Path | str) -> Path:
    """Build the trivial FMU `Yardstick.fmu` into `dest_dir` and return its path."""
    from buildtools.fmi_export import build_python_fmu

    dest_dir = Path(dest_dir)
    dest_dir.mkdir(parents=True, exist_ok=True)
    return build_python_fmu(YARDSTICK_SCRIPT, dest_dir / "Yardstick.fmu", bundle_fmus=False)


def time_round_trips(
    fmu_path: Path | str,
    inputs: dict[str, float],
    outputs: list[str],
    n: int,
    step_size: float,
    parameters: dict[str, float | int] | None = None,
    vary: Callable[[int], dict[str, float]] | None = None,
    repeats: int = 3,
) -> float:
    """Best-of-`repeats` mean cost (us) of one set-inputs / doStep / get-outputs round trip.

    `inputs` are Real inputs set at every step (`vary(k)` may replace some of them per step),
    `parameters` are set before initialisation (Real or Integer by their modelDescription type).
    """
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu_path))
    refs = {v.name: v for v in md.modelVariables}
    unzipdir = extract(str(fmu_path))
    best = float("inf")
    try:
        for rep in range(repeats):
            fmu = FMU2Slave(
                guid=md.guid,
                unzipDirectory=unzipdir,
                modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=f"bench{rep}",
            )
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            for name, value in (parameters or {}).items():
                var = refs[name]
                if var.type == "Integer":
                    fmu.setInteger([var.valueReference], [int(value)])
                else:
                    fmu.setReal([var.valueReference], [float(value)])
            in_refs = [refs[k].valueReference for k in inputs]
            out_refs = [refs[k].valueReference for k in outputs]
            values = [float(x) for x in inputs.values()]
            fmu.setReal(in_refs, values)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            per_step = None
            if vary is not None:
                names = list(inputs)
                per_step = []
                for k in range(n):
                    row = dict(zip(names, values, strict=True))
                    row.update(vary(k))
                    per_step.append([row[name] for name in names])
            t = 0.0
            start = time.perf_counter()
            for k in range(n):
                fmu.setReal(in_refs, per_step[k] if per_step is not None else values)
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step_size)
                fmu.getReal(out_refs)
                t += step_size
            elapsed = time.perf_counter() - start
            fmu.terminate()
            fmu.freeInstance()
            best = min(best, elapsed / n * 1e6)
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)
    return best


def yardstick_round_trip_us(n: int = 20000, fmu_path: Path | str | None = None) -> float:
    """Cost (us) of one yardstick round trip (set u, doStep, get y), best of 3 runs of `n` steps.

    Builds the yardstick into a temporary directory unless `fmu_path` is given.
    """
    if fmu_path is not None:
        return time_round_trips(fmu_path, {"u": 1.0}, ["y"], n, 1e-3)
    with tempfile.TemporaryDirectory(prefix="yardstick_") as tmp:
        return time_round_trips(build_yardstick(tmp), {"u": 1.0}, ["y"], n, 1e-3)


if __name__ == "__main__":
    print(f"yardstick round trip (set u, doStep, get y): {yardstick_round_trip_us():.2f} us")
