"""At run time the FMUs need numpy only (numba optional): no bundled module imports scipy, and every
FMU runs its reference inputs (<Model>_in.csv) in a Python where importing scipy fails."""

from __future__ import annotations

import ast
import subprocess
import sys

import pytest

from buildtools.build import FMU_SOURCES, build_fmu
from buildtools.fmi_export import bundled_sources
from fmus.reference import results

#: what the FMUs' bundled code may import beyond the standard library and the bundled fmus package
RUNTIME_PACKAGES = {"numpy", "numba", "llvmlite"}


def _imported_top_level(source: str) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("source", FMU_SOURCES, ids=lambda s: s.model_name)
def test_bundled_code_imports_numpy_but_not_scipy(source):
    imported = set().union(*(_imported_top_level(p.read_text()) for p in bundled_sources(source.script)))
    third_party = imported - set(sys.stdlib_module_names) - {"fmus", "pythonfmu", "__future__"}
    assert "scipy" not in imported
    assert third_party <= RUNTIME_PACKAGES, third_party


_RUN_WITHOUT_SCIPY = r'''
import csv, importlib.abc, math, sys

class NoScipy(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "scipy" or name.startswith("scipy."):
            raise ModuleNotFoundError(f"No module named {name!r} (blocked by the test)", name=name)

sys.meta_path.insert(0, NoScipy())
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

fmu, table = sys.argv[1], sys.argv[2]
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
rows = []
if table != "-":
    with open(table, newline="") as f:
        rows = list(csv.DictReader(f))
slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="lean")
slave.instantiate()
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.exitInitializationMode()
h = 1e-3
for k in range(max(len(rows), 100)):
    if rows:
        row = rows[min(k, len(rows) - 1)]
        names = [n for n in row if n != "time"]
        slave.setReal([vr[n] for n in names], [float(row[n]) for n in names])
    slave.doStep(k * h, h)
    assert all(math.isfinite(y) for y in slave.getReal(outputs))
slave.terminate()
slave.freeInstance()
assert not [m for m in sys.modules if m == "scipy" or m.startswith("scipy.")]
print("ran", k + 1, "steps without scipy")
'''


@pytest.mark.parametrize("source", FMU_SOURCES, ids=lambda s: s.model_name)
def test_runs_in_a_python_without_scipy(source, tmp_path):
    fmu = build_fmu(source, tmp_path)
    table = results.folder(source.model_name) / f"{source.model_name}_in.csv"
    table_arg = str(table) if table.is_file() else "-"
    proc = subprocess.run([sys.executable, "-c", _RUN_WITHOUT_SCIPY, str(fmu), table_arg],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "without scipy" in proc.stdout
