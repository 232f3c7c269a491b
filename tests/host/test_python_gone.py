"""Hosts that call an FMU after their Python interpreter is gone: every FMI function returns
fmi2Error (fmi2FreeInstance: nothing) without touching Python, and the process exits 0.

* fmi2_embed.c embeds CPython, runs the toy FMU, calls Py_FinalizeEx, then calls the FMU again;
* a Python host exits holding live instances, whose native cleanup (a C exit handler, as a C++
  engine's static destructor) calls fmi2Terminate and fmi2FreeInstance after the interpreter has
  finalised; and libcosim's Python API, exiting without deleting its execution.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import pytest
from host_support import HERE, REPO, BuiltFmu, real_fmu

RUNS = 3
FMI2_ERROR = 3
AFTER = ("fmi2GetReal", "fmi2SetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString",
         "fmi2SetDebugLogging", "fmi2GetStatus", "fmi2GetRealStatus", "fmi2CancelStep", "fmi2GetFMUstate",
         "fmi2SetFMUstate", "fmi2DoStep", "fmi2Terminate", "fmi2Reset")


def _cc() -> str:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler on this machine")
    return cc


@pytest.fixture(scope="module")
def embed_exe(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """tests/host/fmi2_embed.c linked with this interpreter's shared libpython."""
    import fmpy

    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        pytest.skip("this Python has no shared libpython to embed")
    include, libdir = sysconfig.get_paths()["include"], sysconfig.get_config_var("LIBDIR")
    exe = tmp_path_factory.mktemp("embed") / "fmi2_embed"
    cmd = [_cc(), "-std=c11", "-O1", "-Wall", "-Wextra", "-Werror", f"-I{include}",
           f"-I{Path(fmpy.__file__).parent / 'c-code'}", "-o", str(exe), str(HERE / "fmi2_embed.c"),
           f"-L{libdir}", f"-Wl,-rpath,{libdir}", f"-lpython{sysconfig.get_config_var('LDVERSION')}", "-ldl"]
    result = subprocess.run(cmd, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return exe


def run_embed(exe: Path, fmu: BuiltFmu, *extra: str) -> subprocess.CompletedProcess:
    env = {"PATH": "/usr/bin:/bin", "PYTHONHOME": sys.base_prefix,  # as `harness env` says for such a host
           "PYTHONPATH": sysconfig.get_paths()["purelib"], "STEWART_NO_NUMBA": "1"}
    return subprocess.run([str(exe), str(fmu.unzipped), fmu.identifier, fmu.guid, "5", *extra],
                          capture_output=True, text=True, timeout=300, env=env)


def statuses(stdout: str) -> dict[str, int]:
    return {name: int(value) for name, value in (ln.split() for ln in stdout.splitlines()
                                                 if ln.startswith("fmi2") and ln.split()[-1].isdigit())}


def test_an_embedding_host_that_finalised_its_python_gets_fmi2error(embed_exe: Path,
                                                                    toy_fmu: BuiltFmu) -> None:
    for _ in range(RUNS):
        result = run_embed(embed_exe, toy_fmu)
        assert result.returncode == 0, f"exit {result.returncode}:\n{result.stdout}\n{result.stderr}"
        assert [f"step {k} ok" for k in range(5)] == result.stdout.splitlines()[:5]
        assert statuses(result.stdout) == dict.fromkeys(AFTER, FMI2_ERROR)
        assert result.stdout.splitlines()[-3:] == ["fmi2FreeInstance returned", "fmi2Instantiate null",
                                                   "done"]


def test_the_same_calls_reach_python_while_it_lives(embed_exe: Path, toy_fmu: BuiltFmu) -> None:
    """The control run: without the finalisation the FMU answers (so the refusals above are the
    liveness check's, not an error of the calls themselves)."""
    result = run_embed(embed_exe, toy_fmu, "--keep")
    assert result.returncode == 0, result.stderr
    found = statuses(result.stdout)
    assert found["fmi2GetReal"] == 0 and found["fmi2Terminate"] == 0, result.stdout
    assert result.stdout.splitlines()[-2:] == ["fmi2Instantiate instance", "done"]


CLEANUP_AT_EXIT = r"""
#include <stdio.h>
#include <stdlib.h>
typedef int status_fn(void *);
typedef void free_fn(void *);
static status_fn *terminate_;
static free_fn *free_;
static void *instance_;
static void at_exit(void) { /* runs after Py_FinalizeEx, like a C++ static destructor */
    int s = terminate_(instance_);
    free_(instance_);
    fprintf(stderr, "cleanup at exit: fmi2Terminate %d, fmi2FreeInstance returned\n", s);
}
void hold(status_fn *terminate, free_fn *free_instance, void *instance) {
    terminate_ = terminate;
    free_ = free_instance;
    instance_ = instance;
    atexit(at_exit);
}
"""

HOLDING = """
import ctypes, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path, cleanup = sys.argv[1], ctypes.CDLL(sys.argv[2])
md = read_model_description(path)
slaves = []
for name in ("a", "b"):
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    for k in range(5):
        slave.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
    slaves.append(slave)
lib = slaves[0].dll
cleanup.hold(ctypes.cast(lib.fmi2Terminate, ctypes.c_void_p),
             ctypes.cast(lib.fmi2FreeInstance, ctypes.c_void_p), ctypes.c_void_p(slaves[0].component))
print("holding", len(slaves))
"""


def test_a_python_host_exiting_with_live_instances_and_native_cleanup_exits_zero(
        toy_fmu: BuiltFmu, tmp_path: Path) -> None:
    source = tmp_path / "cleanup.c"
    source.write_text(CLEANUP_AT_EXIT)
    lib = tmp_path / "libcleanup.so"
    subprocess.run([_cc(), "-shared", "-fPIC", "-o", str(lib), str(source)], check=True)
    for _ in range(RUNS):
        result = subprocess.run([sys.executable, "-c", textwrap.dedent(HOLDING), str(toy_fmu.fmu), str(lib)],
                                capture_output=True, text=True, timeout=300, cwd=REPO)
        assert result.returncode == 0, result.stderr[-3000:]
        assert result.stdout.strip() == "holding 2"
        assert f"cleanup at exit: fmi2Terminate {FMI2_ERROR}, fmi2FreeInstance returned" in result.stderr


LIBCOSIM_LEAVING = """
import sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
log_output_level(CosimLogLevel.ERROR)
execution = CosimExecution.from_ssp_file(ssp_path=sys.argv[1])
execution.simulate_until(target_time=int(0.005e9))
print("stepped")
"""


def test_libcosim_exiting_without_deleting_its_execution_exits_zero(
        tmp_path_factory: pytest.TempPathFactory, tmp_path: Path) -> None:
    pytest.importorskip("libcosimpy")
    fmu = real_fmu("PlatformDynamics", tmp_path_factory)
    folder = tmp_path / "ssp"
    (folder / "resources").mkdir(parents=True)
    shutil.copy2(fmu.fmu, folder / "resources" / "PlatformDynamics.fmu")
    (folder / "SystemStructure.ssd").write_text(SINGLE_COMPONENT_SSD)
    for _ in range(2):
        result = subprocess.run([sys.executable, "-c", textwrap.dedent(LIBCOSIM_LEAVING), str(folder)],
                                capture_output=True, text=True, timeout=300, cwd=REPO,
                                env={**os.environ, "STEWART_NO_NUMBA": "1"})
        assert result.returncode == 0, result.stderr[-3000:]
        assert result.stdout.strip().endswith("stepped")


SINGLE_COMPONENT_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:osp="https://opensimulationplatform.com/SSP/OSPAnnotations" version="1.0" name="one">
  <ssd:System name="one">
    <ssd:Elements>
      <ssd:Component name="platform" source="resources/PlatformDynamics.fmu"/>
    </ssd:Elements>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.001"/></osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""
