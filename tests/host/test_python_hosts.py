"""Our FMUs in Python hosts (plain fmpy scripts), each in a fresh interpreter that then exits
normally: exit status 0 with numba on, with and without fmi2FreeInstance; two builds of one FMU
side by side each run their own code."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from host_support import HERE, REPO, real_fmu, unzip

RUNS = 2  # the exit-time abort of pythonfmu 0.7 showed in 2 to 10 runs of 10; bench/hosts.py repeats


def run_script(code: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code), *args], capture_output=True,
                          text=True, timeout=300, cwd=REPO)


SIMULATE = """
import sys
from fmpy import simulate_fmu
result = simulate_fmu(sys.argv[1], stop_time=0.02, output_interval=1e-3)
print("z", result["z"][-1], "numba" in sys.modules)
"""

SLAVE = """
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path, free = sys.argv[1], sys.argv[2] == "free"
md = read_model_description(path)
slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="s")
slave.instantiate()
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.exitInitializationMode()
for k in range(20):
    slave.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
vr = {v.name: v.valueReference for v in md.modelVariables}
print("z", slave.getReal([vr["z"]])[0], "numba" in sys.modules)
if free:
    slave.terminate()
    slave.freeInstance()
"""


@pytest.mark.parametrize(("script", "mode"), [(SIMULATE, ""), (SLAVE, "free"), (SLAVE, "no-free")])
def test_fmpy_scripts_exit_zero_with_numba(script: str, mode: str,
                                           tmp_path_factory: pytest.TempPathFactory) -> None:
    fmu = real_fmu("PlatformDynamics", tmp_path_factory)
    for _ in range(RUNS):
        proc = run_script(script, str(fmu.fmu), mode)
        assert proc.returncode == 0, proc.stderr[-3000:]
        assert proc.stdout.startswith("z 1.39"), proc.stdout  # the platform sags from 1.40 m, no forces
        assert proc.stdout.split()[-1] == "True", "numba was not loaded by the FMU"


def test_two_builds_of_one_fmu_each_run_their_own_code(tmp_path: Path) -> None:
    """Two builds whose bundled `fmus` differ in one constant, loaded in one process (which has
    imported the checkout's own `fmus` first, as harness does): each reports its own."""
    import shutil

    from buildtools.fmi_export import build_python_fmu

    folders = []
    for marker in (1.0, 2.0):
        source = tmp_path / f"src{marker:g}" / "fmus"
        shutil.copytree(REPO / "fmus", source, ignore=shutil.ignore_patterns("__pycache__"))
        with open(source / "common" / "errors.py", "a") as f:
            f.write(f"\nBUILD_MARKER = {marker!r}\n")
        fmu = build_python_fmu(HERE / "marker_fmu.py", tmp_path / f"b{marker:g}" / "Marker.fmu",
                               fmus_source=source)
        folders.append(unzip(fmu, tmp_path / f"b{marker:g}" / "unzipped", "Marker"))
    code = """
    import sys
    import fmus.common.errors  # the host's own copy (BUILD_MARKER absent) is imported first
    from fmpy.fmi2 import FMU2Slave
    values = []
    for folder, guid in zip(sys.argv[1::2], sys.argv[2::2]):
        s = FMU2Slave(guid=guid, unzipDirectory=folder, modelIdentifier="Marker", instanceName=folder)
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1)
        values.append(s.getReal([0])[0])
    print(values, hasattr(fmus.common.errors, "BUILD_MARKER"))
    """
    proc = run_script(code, *(arg for f in folders for arg in (str(f.unzipped), f.guid)))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.split() == ["[1.0,", "2.0]", "False"]


def test_a_later_extraction_serves_lazy_imports_after_the_first_is_deleted(tmp_path: Path) -> None:
    """fmpy extracts an FMU anew for each simulate_fmu and deletes the folder afterwards; the code
    stays imported. A module first imported in a later run must come from the later folder."""
    from buildtools.fmi_export import build_python_fmu

    fmu = build_python_fmu(HERE / "marker_fmu.py", tmp_path / "Marker.fmu")
    code = """
    import shutil, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(sys.argv[1])
    for run in range(2):
        folder = extract(sys.argv[1])
        s = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier="Marker", instanceName=f"m{run}")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        if run == 1:  # the first step imports a module the first run never needed
            s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1)
        s.terminate()
        s.freeInstance()
        shutil.rmtree(folder)
    print("ok")
    """
    proc = run_script(code, str(fmu))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip() == "ok"
