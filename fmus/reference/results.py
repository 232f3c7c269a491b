"""Write, check and run the FMUs' reference results.

    .venv/bin/python -m fmus.reference.results           # rewrite the CSVs that are not current
    .venv/bin/python -m fmus.reference.results --force   # rewrite every one
    .venv/bin/python -m fmus.reference.results --check   # exit 1 if a committed CSV is not current

The CSVs sit beside each FMU's README (fmus/<folder>/). A committed CSV is current when it has the
generator's columns and times and its values are within round-off of what the generator computes on
this machine (`stale_columns`): never byte for byte, because the reference computations go through
BLAS/LAPACK and numpy's SIMD loops, whose last bits depend on the CPU.

`run_fmu` runs a built FMU through fmpy on a case's inputs, the way a Gauss-Seidel master does:
doStep(t, h) with the inputs of t, then set the inputs of t + h and get the outputs (feed-through
outputs follow the new inputs).
"""

from __future__ import annotations

import argparse
import csv
import importlib
import io
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from fmus.common import vocabulary as vocab
from fmus.reference.case import Case

PACKAGE = Path(__file__).resolve().parent.parent
_MODELS = {m.name: m for m in vocab.MODELS}


def folder(model: str) -> Path:
    """The FMU's folder (where its README and CSVs are)."""
    return PACKAGE / _MODELS[model].folder


def reference_module(model: str):
    """`fmus.<folder>.reference.result`: the model's case and its independent computation."""
    return importlib.import_module(f"fmus.{_MODELS[model].folder.replace('/', '.')}.reference.result")


def case(model: str) -> Case:
    return reference_module(model).CASE


def reference_outputs(model: str) -> dict[str, np.ndarray]:
    """Every output at every grid time, computed independently of the FMU's model code."""
    return reference_module(model).outputs(case(model))


def _csv(columns: dict[str, np.ndarray], time: np.ndarray) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["time", *columns])
    for k, t in enumerate(time):
        writer.writerow([repr(float(t)), *(repr(float(v[k])) for v in columns.values())])
    return out.getvalue()


def csv_texts(model: str) -> dict[Path, str]:
    """The text of `<Model>_ref.csv` (and `<Model>_in.csv` when the FMU has inputs)."""
    c = case(model)
    texts = {folder(model) / f"{model}_ref.csv": _csv(reference_outputs(model), c.time)}
    inputs = c.input_table()
    if inputs:
        texts[folder(model) / f"{model}_in.csv"] = _csv(inputs, c.time)
    return texts


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """A reference CSV as columns (time included)."""
    with open(path, newline="") as f:
        return _columns(f.read())


def _columns(text: str) -> dict[str, np.ndarray]:
    rows = list(csv.reader(io.StringIO(text)))
    return {name: np.array([float(r[j]) for r in rows[1:]]) for j, name in enumerate(rows[0])}


#: An output column is current within this fraction of the tolerance its result.py states: the
#: committed reference then judges the FMU as the regenerated one would, to a tenth of the tolerance.
#: Machines differ by round-off only (BLAS kernels, SIMD loops): at most ~6e-3 of a stated tolerance
#: (the holding forces, through 150x150 solves, with OpenBLAS's Sandybridge, Haswell or Zen kernels);
#: a changed reference computation moves the values by much more.
CURRENT_FRACTION = 0.1
#: An input column (a function of t, the platform's holding forces through 150x150 solves: up to
#: ~1.2e-13 relative between kernels) is current within this relative round-off of its largest magnitude.
INPUT_RTOL = 1e-11


def stale_columns(model: str, path: Path, text: str) -> list[str]:
    """What makes the committed CSV `path` differ from the generator's `text` (empty: current): a
    missing file, other columns or times (exact), or a value off by more than the column's allowance
    (`CURRENT_FRACTION` of the output's stated tolerance, `INPUT_RTOL` of an input's magnitude)."""
    if not path.is_file():
        return [f"{path.name} is missing"]
    committed, fresh = read_csv(path), _columns(text)
    if list(committed) != list(fresh):
        return [f"columns {list(committed)} instead of {list(fresh)}"]
    if committed["time"].shape != fresh["time"].shape or not np.array_equal(committed["time"], fresh["time"]):
        return ["other times"]
    tolerance = case(model).tolerance
    stale = []
    for name, want in fresh.items():
        if name == "time":
            continue
        allowed = (CURRENT_FRACTION * tolerance[name] if name in tolerance
                   else INPUT_RTOL * float(np.max(np.abs(want))))
        err = float(np.max(np.abs(committed[name] - want)))
        if not err <= allowed:
            stale.append(f"{name}: {err:.3g} > {allowed:.3g}")
    return stale


def run_fmu(fmu: Path, c: Case) -> dict[str, np.ndarray]:
    """Every output of the built FMU at every grid time of the case (fmpy, co-simulation)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu))
    by_name = {v.name: v for v in md.modelVariables}
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    unzipped = extract(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="reference")

    def set_values(values) -> None:
        for name, value in values.items():
            var = by_name[name]
            setters = {"Real": slave.setReal, "Integer": slave.setInteger, "Boolean": slave.setBoolean}
            setter = setters[var.type]
            setter([var.valueReference], [value])

    def get_outputs() -> list[float]:
        return slave.getReal([v.valueReference for v in outputs])

    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        set_values(c.parameters)
        set_values(c.inputs(0.0))
        slave.exitInitializationMode()
        rows = [get_outputs()]
        for t, t_next in zip(c.time[:-1], c.time[1:], strict=True):
            slave.doStep(currentCommunicationPoint=float(t), communicationStepSize=c.h)
            set_values(c.inputs(float(t_next)))  # feed-through outputs are those of the new inputs
            rows.append(get_outputs())
        slave.terminate()
    finally:
        slave.freeInstance()
    data = np.array(rows)
    return {v.name: data[:, j] for j, v in enumerate(outputs)}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="write or check the FMUs' reference CSVs")
    parser.add_argument("--check", action="store_true", help="exit 1 if a committed CSV is not current")
    parser.add_argument("--force", action="store_true", help="rewrite every CSV, current or not")
    parser.add_argument("models", nargs="*", default=list(_MODELS))
    args = parser.parse_args(argv)
    stale = []
    for model in args.models:
        for path, text in csv_texts(model).items():
            why = stale_columns(model, path, text)
            if args.check:
                if why:
                    stale.append(f"{path} is not current ({'; '.join(why[:3])}): "
                                 "python -m fmus.reference.results")
            elif why or args.force:
                path.write_text(text)
                print(f"wrote {path}")
    for line in stale:
        print(line)
    return 1 if stale else 0


if __name__ == "__main__":
    raise SystemExit(main())
