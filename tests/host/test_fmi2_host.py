"""Our FMUs in an FMI host that is not a Python program, started with an empty environment.

The C importer (fmi2_host.c) calls nothing but FMI 2.0 functions. Every FMU must load, match fmpy
bit for bit, report errors as FMI 2.0 says, and leave the process with exit status 0 however the
host ends (with or without fmi2Terminate, fmi2FreeInstance, dlclose). docs/HOSTS.md states the same.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import moving_inputs
import pytest
from host_support import REAL_FMUS, BuiltFmu, real_fmu

N_STEPS = 200
#: The whole environment of every host run: no Python variable, no python3 on PATH.
EMPTY_ENV = {"PATH": "/usr/bin:/bin"}
END_MODES = ("dlclose", "free", "terminate", "none")


# ------------------------------------------------------------------ what the host runs
def host_plan(fmu: BuiltFmu, ramps: dict[str, tuple[float, float]] | None = None
              ) -> tuple[float, list[tuple[int, float, float]], list[int]]:
    """Step size, Real inputs (vr, a, b: u_k = a + b k) and Real outputs of an FMU.

    Inputs follow `ramps` (name: (a, b)) where given; the others are held at their start values,
    except the toy's, which ramps.
    """
    from fmpy import read_model_description

    md = read_model_description(str(fmu.fmu))
    step = 1e-3
    if md.defaultExperiment is not None and md.defaultExperiment.stepSize:
        step = float(md.defaultExperiment.stepSize)
    inputs, outputs = [], []
    for v in md.modelVariables:
        if v.type != "Real":
            continue
        if v.causality == "input":
            a = float(v.start or 0.0)
            a, b = (ramps or {}).get(v.name, (a, 0.25 if fmu.name == "ToyHost" else 0.0))
            inputs.append((v.valueReference, a, b))
        elif v.causality == "output":
            outputs.append(v.valueReference)
    return step, inputs, outputs


def value_references(fmu: BuiltFmu, values: dict[str, float]) -> dict[int, float]:
    """`values` by name, keyed by the FMU's value references."""
    from fmpy import read_model_description

    vr = {v.name: v.valueReference for v in read_model_description(str(fmu.fmu)).modelVariables}
    return {vr[name]: value for name, value in values.items()}


def run_host(host_exe: Path, fmu: BuiltFmu, *extra: str, env: dict[str, str] | None = None,
             sets: dict[int, float] | None = None, n_steps: int = N_STEPS, guid: str | None = None,
             wrapper: tuple[str, ...] = (), ramps: dict[str, tuple[float, float]] | None = None
             ) -> subprocess.CompletedProcess:
    step, inputs, outputs = host_plan(fmu, ramps)
    cmd = [*wrapper, str(host_exe), str(fmu.unzipped), fmu.identifier, guid or fmu.guid, repr(step),
           str(n_steps)]
    for vr, value in (sets or {}).items():
        cmd += ["--set", f"{vr}={value!r}"]
    for vr, a, b in inputs:
        cmd += ["--input", f"{vr}={a!r}:{b!r}"]
    for vr in outputs:
        cmd += ["--out", str(vr)]
    return subprocess.run([*cmd, *extra], env=env or EMPTY_ENV, capture_output=True, text=True, timeout=600)


def parse_rows(stdout: str) -> list[list[float]]:
    return [[float(x) for x in line.split()] for line in stdout.splitlines() if line.strip()]


def fmpy_rows(
    fmu: BuiltFmu, sets: dict[int, float] | None = None, n_steps: int = N_STEPS,
    ramps: dict[str, tuple[float, float]] | None = None,
) -> list[list[float]]:
    """The same call sequence as fmi2_host, run by fmpy in this Python process."""
    from fmpy.fmi2 import FMU2Slave

    step, inputs, outputs = host_plan(fmu, ramps)
    slave = FMU2Slave(guid=fmu.guid, unzipDirectory=str(fmu.unzipped), modelIdentifier=fmu.identifier,
                      instanceName="fmpy")
    slave.instantiate()
    try:
        if sets:
            slave.setReal(list(sets), list(sets.values()))
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        rows = []
        for k in range(n_steps + 1):
            t = 0.0 + float(k) * step
            rows.append([t, *slave.getReal(outputs)] if outputs else [t])
            if k == n_steps:
                break
            if inputs:
                slave.setReal([vr for vr, _, _ in inputs], [a + b * float(k) for _, a, b in inputs])
            slave.doStep(currentCommunicationPoint=t, communicationStepSize=step)
        slave.terminate()
    finally:
        slave.freeInstance()
    return rows


def assert_clean_failure(result: subprocess.CompletedProcess, code: int, *messages: str) -> None:
    """A normal exit with `code` (not death by a signal) and every message in stderr."""
    assert result.returncode >= 0, f"killed by signal {-result.returncode}:\n{result.stderr}"
    assert result.returncode == code, result.stderr
    for message in messages:
        assert message in result.stderr, f"{message!r} not in stderr:\n{result.stderr}"


def needed_libraries(binary: Path) -> list[str]:
    """DT_NEEDED entries of an ELF file (readelf from binutils, which comes with the compiler)."""
    readelf = shutil.which("readelf")
    if readelf is None:
        pytest.skip("readelf (binutils) is not installed")
    out = subprocess.run([readelf, "-d", str(binary)], capture_output=True, text=True, check=True).stdout
    return re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", out)


def broken_copy(fmu: BuiltFmu, tmp_path: Path, **cfg: str) -> BuiltFmu:
    """An unzipped copy of `fmu` with keys of resources/fmi2_python.cfg replaced."""
    folder = tmp_path / "broken"
    shutil.copytree(fmu.unzipped, folder)
    cfg_file = folder / "resources" / "fmi2_python.cfg"
    lines = cfg_file.read_text().splitlines()
    for key, value in cfg.items():
        kept = [ln for ln in lines if not ln.startswith(f"{key}=")]
        lines = kept + [f"{key}={v}" for v in value.split(";")]
    cfg_file.write_text("\n".join(lines) + "\n")
    return BuiltFmu(fmu.name, fmu.fmu, folder, fmu.identifier, fmu.guid)


# ------------------------------------------------------------------ the importer and the binary
def test_neither_host_nor_fmu_binary_links_python(host_exe: Path, toy_fmu: BuiltFmu) -> None:
    binary = toy_fmu.unzipped / "binaries" / "linux64" / f"{toy_fmu.identifier}.so"
    for path in (host_exe, binary):
        needed = needed_libraries(path)
        assert needed, "links at least libc"
        assert not [n for n in needed if "python" in n], (path, needed)


def test_host_usage_error_is_reported(host_exe: Path) -> None:
    result = subprocess.run([str(host_exe)], capture_output=True, text=True, env=EMPTY_ENV)
    assert_clean_failure(result, 2, "usage: fmi2_host")


def test_missing_binary_is_a_dlopen_error(host_exe: Path, toy_fmu: BuiltFmu, tmp_path: Path) -> None:
    fmu = BuiltFmu("ToyHost", toy_fmu.fmu, tmp_path, "NoSuchModel", toy_fmu.guid)
    result = run_host(host_exe, fmu)
    assert_clean_failure(result, 3, "fmi2_host: dlopen failed:", "NoSuchModel.so: cannot open shared object")


# ------------------------------------------------------------------ bit-exact, empty environment
def test_toy_matches_fmpy_an_analytic_answer_and_the_recorded_python(host_exe: Path,
                                                                     toy_fmu: BuiltFmu) -> None:
    sets = {0: 3.0, 1: 0.5}  # k, x0
    result = run_host(host_exe, toy_fmu, sets=sets)
    assert result.returncode == 0, result.stderr
    rows = parse_rows(result.stdout)
    assert rows == fmpy_rows(toy_fmu, sets=sets)
    # independent check: u_k = k/4, x_n = x0 + h sum_{k<n} k u_k, y_n = k u_{n-1}
    h, n = rows[1][0], len(rows) - 1
    assert rows[-1][1] == pytest.approx(3.0 * 0.25 * (n - 1))
    assert rows[-1][2] == pytest.approx(0.5 + 3.0 * 0.25 * h * n * (n - 1) / 2, rel=1e-12)
    # with no variable set, the FMU ran on the interpreter, stdlib and packages the build recorded
    import sys

    import numpy

    assert f"numpy={os.path.realpath(numpy.__file__)}" in result.stderr
    assert f"os={os.path.realpath(os.__file__)}" in result.stderr
    from buildtools.fmi_export import libpython_path

    assert f"libpython={libpython_path()}" in result.stderr
    assert f"prefix={sys.base_prefix}" in result.stderr  # no site: the venv is a path, not a prefix
    assert (f"[fmi2OK] host logPythonRuntime: Python {sys.version.split()[0]} at {sys.executable} "
            f"(libpython {libpython_path()}): the interpreter the FMU was built with") in result.stderr


@pytest.mark.parametrize("name", REAL_FMUS)
def test_real_fmu_matches_fmpy_bit_for_bit(host_exe: Path, name: str,
                                           tmp_path_factory: pytest.TempPathFactory) -> None:
    """With the inputs ramped through the FMU's reference case (and its Real parameters set), so
    that the outputs move and a host that dropped an fmi2SetReal would not match."""
    fmu = real_fmu(name, tmp_path_factory)
    ramps = moving_inputs.ramps(name, N_STEPS)
    sets = value_references(fmu, moving_inputs.real_parameters(name))
    result = run_host(host_exe, fmu, sets=sets, ramps=ramps)
    assert result.returncode == 0, result.stderr
    rows = parse_rows(result.stdout)
    assert len(rows) == N_STEPS + 1
    assert rows == fmpy_rows(fmu, sets=sets, ramps=ramps)
    outputs = [row[1:] for row in rows]
    assert moving_inputs.moving_columns(outputs) >= len(outputs[0]) // 4, "the outputs move"
    if ramps:  # the inputs reach the outputs: held inputs give other rows
        held = [row[1:] for row in fmpy_rows(fmu, sets=sets)]
        assert held != outputs


@pytest.mark.parametrize("scope", ["--local", "--global"])
@pytest.mark.parametrize("end", END_MODES)
def test_every_way_of_leaving_exits_zero(host_exe: Path, toy_fmu: BuiltFmu, scope: str, end: str) -> None:
    extra = ("--end", end) if scope == "--local" else ("--global", "--end", end)
    for _ in range(1):  # heap corruption at exit is intermittent: bench/hosts.py repeats
        result = run_host(host_exe, toy_fmu, *extra, n_steps=5)
        assert result.returncode == 0, result.stderr


@pytest.mark.parametrize("name", REAL_FMUS)
def test_real_fmus_exit_zero_without_any_cleanup(host_exe: Path, name: str,
                                                 tmp_path_factory: pytest.TempPathFactory) -> None:
    fmu = real_fmu(name, tmp_path_factory)
    for extra in (("--end", "none"), ("--global", "--end", "dlclose")):
        result = run_host(host_exe, fmu, *extra, n_steps=5)
        assert result.returncode == 0, result.stderr


def test_python_variables_of_the_host_environment_do_not_matter(host_exe: Path, toy_fmu: BuiltFmu,
                                                                tmp_path: Path) -> None:
    """The embedded interpreter is isolated: wrong PYTHONHOME/PYTHONPATH or a broken python3 on
    PATH (which decided the stdlib of pythonfmu's binaries) change nothing."""
    fake = tmp_path / "fakepython"
    (fake / "bin").mkdir(parents=True)
    (fake / "bin" / "python3").write_text("#!/bin/sh\n")
    (fake / "bin" / "python3").chmod(0o755)
    env = {"PATH": f"{fake / 'bin'}:/usr/bin:/bin", "PYTHONHOME": str(tmp_path / "none"),
           "PYTHONPATH": str(tmp_path / "none")}
    result = run_host(host_exe, toy_fmu, env=env, n_steps=20)
    assert result.returncode == 0, result.stderr
    assert parse_rows(result.stdout) == fmpy_rows(toy_fmu, n_steps=20)


# ------------------------------------------------------------------ errors as FMI 2.0 says
def test_wrong_guid_is_refused(host_exe: Path, toy_fmu: BuiltFmu) -> None:
    result = run_host(host_exe, toy_fmu, n_steps=2, guid="not-the-guid")
    assert_clean_failure(result, 5, "GUID 'not-the-guid' is not this FMU's", toy_fmu.guid,
                         "fmi2_host: fmi2Instantiate returned NULL")


def test_model_description_of_another_build_is_refused(host_exe: Path, toy_fmu: BuiltFmu,
                                                       tmp_path: Path) -> None:
    """A host reads the GUID from modelDescription.xml: one swapped in from another build of the
    FMU (another GUID) no longer matches what the binaries and resources were built with."""
    fmu = broken_copy(toy_fmu, tmp_path)
    md = fmu.unzipped / "modelDescription.xml"
    md.write_text(md.read_text().replace(toy_fmu.guid, "0000-another-build"))
    result = run_host(host_exe, fmu, n_steps=2, guid="0000-another-build")
    assert_clean_failure(result, 5, "is not this FMU's", toy_fmu.guid)


@pytest.mark.parametrize("content", [None, "no_such_module"])
def test_bad_slave_module_is_an_instantiate_error(host_exe: Path, toy_fmu: BuiltFmu, tmp_path: Path,
                                                  content: str | None) -> None:
    fmu = broken_copy(toy_fmu, tmp_path)
    slavemodule = fmu.unzipped / "resources" / "slavemodule.txt"
    if content is None:
        slavemodule.unlink()
    else:
        slavemodule.write_text(content)
    result = run_host(host_exe, fmu, n_steps=2)
    assert_clean_failure(result, 5, "slavemodule.txt", "fmi2_host: fmi2Instantiate returned NULL")


def test_bad_parameter_is_fmi2error_from_exit_initialization(
    host_exe: Path, tmp_path_factory: pytest.TempPathFactory
) -> None:
    fmu = real_fmu("HydraulicActuator", tmp_path_factory)
    from fmpy import read_model_description

    vr = next(v.valueReference for v in read_model_description(str(fmu.fmu)).modelVariables if v.name == "A1")
    result = run_host(host_exe, fmu, sets={vr: 0.0}, n_steps=2)
    assert_clean_failure(result, 8, "fmi2ExitInitializationMode returned fmi2Error", "A1")


def test_fmus_instantiated_at_once_from_threads_share_one_interpreter(
    threads_exe: Path, tmp_path_factory: pytest.TempPathFactory
) -> None:
    """Each FMU carries its own loader; the first start of the interpreter is serialised across
    all of them (without it: segfaults or both NULL, measured in 8 of 8 runs)."""
    names = ("Setpoint", "HydraulicActuator", "PlatformDynamics")
    fmus = [real_fmu(name, tmp_path_factory) for name in names]
    args = [str(a) for f in fmus for a in (f.unzipped, f.identifier, f.guid)]
    for _ in range(3):
        result = subprocess.run([str(threads_exe), *args], env=EMPTY_ENV, capture_output=True, text=True,
                                timeout=300)
        assert result.returncode == 0, result.stderr[-3000:]
        assert result.stdout.strip() == "3 of 3 instantiated"


# ------------------------------------------------------------------ memory
@pytest.mark.slow
def test_valgrind_sees_no_access_to_freed_memory(
    host_exe: Path, tmp_path_factory: pytest.TempPathFactory
) -> None:
    """Deterministic where the crash is not: pythonfmu 0.7's binaries show one read of a block
    freed by __run_exit_handlers per FMU binary, even in runs that exit 0. numba is off only to
    keep the run short under valgrind (its JIT takes minutes there); bench/hosts.py runs with it."""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind)")
    fmu = real_fmu("PlatformDynamics", tmp_path_factory)
    env = {**EMPTY_ENV, "STEWART_NO_NUMBA": "1"}
    result = run_host(host_exe, fmu, n_steps=2, env=env, wrapper=(valgrind,))
    assert result.returncode == 0, result.stderr[-3000:]
    assert "ERROR SUMMARY" in result.stderr, result.stderr[-2000:]
    assert "free'd" not in result.stderr, result.stderr[-4000:]
    assert "Invalid free" not in result.stderr
    assert parse_rows(result.stdout)[-1][0] == pytest.approx(2 * host_plan(fmu)[0])
