"""Our FMUs in an FMI host that is not a Python program: the C importer against fmpy, bit for bit.

The expected failure messages are the ones docs/HOSTS.md predicts.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from host_support import REAL_FMUS, BuiltFmu, real_fmu

from harness.host_env import host_environment

N_STEPS = 200
#: A deterministic base environment: no python3 on PATH, nothing inherited from the test run.
BASE_ENV = {"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8"}


def documented_env(**changes: str | None) -> dict[str, str]:
    env = {**BASE_ENV, **host_environment()}
    for name, value in changes.items():
        if value is None:
            env.pop(name, None)
        else:
            env[name] = value
    return env


# ------------------------------------------------------------------ what the host runs
def host_plan(fmu: BuiltFmu) -> tuple[float, list[tuple[int, float, float]], list[int]]:
    """Step size, Real inputs (vr, a, b: u_k = a + b k) and Real outputs of an FMU.

    Inputs are held at their start values, except the toy's, which ramps.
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
            inputs.append((v.valueReference, a, 0.25 if fmu.name == "ToyHost" else 0.0))
        elif v.causality == "output":
            outputs.append(v.valueReference)
    return step, inputs, outputs


def run_host(host_exe: Path, fmu: BuiltFmu, env: dict[str, str], *extra: str,
             sets: dict[int, float] | None = None, n_steps: int = N_STEPS) -> subprocess.CompletedProcess:
    step, inputs, outputs = host_plan(fmu)
    cmd = [str(host_exe), str(fmu.unzipped), fmu.identifier, fmu.guid, repr(step), str(n_steps)]
    for vr, value in (sets or {}).items():
        cmd += ["--set", f"{vr}={value!r}"]
    for vr, a, b in inputs:
        cmd += ["--input", f"{vr}={a!r}:{b!r}"]
    for vr in outputs:
        cmd += ["--out", str(vr)]
    return subprocess.run([*cmd, *extra], env=env, capture_output=True, text=True, timeout=300)


def parse_rows(stdout: str) -> list[list[float]]:
    return [[float(x) for x in line.split()] for line in stdout.splitlines() if line.strip()]


def fmpy_rows(
    fmu: BuiltFmu, sets: dict[int, float] | None = None, n_steps: int = N_STEPS
) -> list[list[float]]:
    """The same call sequence as fmi2_host, run by fmpy in this Python process."""
    from fmpy.fmi2 import FMU2Slave

    step, inputs, outputs = host_plan(fmu)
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


# ------------------------------------------------------------------ the importer itself
def test_host_has_no_python_of_its_own(host_exe: Path) -> None:
    from harness.fmu_postprocess import _patchelf

    needed = _patchelf("--print-needed", str(host_exe)).split()
    assert needed, "the host links at least libc"
    assert not [n for n in needed if "python" in n], needed


def test_host_usage_error_is_reported(host_exe: Path) -> None:
    result = subprocess.run([str(host_exe)], capture_output=True, text=True, env=BASE_ENV)
    assert_clean_failure(result, 2, "usage: fmi2_host")


def test_missing_binary_is_a_dlopen_error(host_exe: Path, toy_fmu: BuiltFmu, tmp_path: Path) -> None:
    fmu = BuiltFmu("ToyHost", toy_fmu.fmu, tmp_path, "NoSuchModel", toy_fmu.guid)
    result = run_host(host_exe, fmu, documented_env())
    assert_clean_failure(result, 3, "fmi2_host: dlopen failed:", "NoSuchModel.so: cannot open shared object")


def test_wrong_guid_is_not_checked_by_pythonfmu(host_exe: Path, toy_fmu: BuiltFmu) -> None:
    """Measured pythonfmu 0.7 quirk: fmi2Instantiate does not compare the GUID."""
    fmu = BuiltFmu("ToyHost", toy_fmu.fmu, toy_fmu.unzipped, toy_fmu.identifier, "not-the-guid")
    assert run_host(host_exe, fmu, documented_env(), n_steps=2).returncode == 0


def test_fmu_crash_in_instantiate_is_reported(host_exe: Path, toy_fmu: BuiltFmu, tmp_path: Path) -> None:
    broken = tmp_path / "broken"
    shutil.copytree(toy_fmu.unzipped, broken)
    (broken / "resources" / "slavemodule.txt").unlink()
    fmu = BuiltFmu("ToyHost", toy_fmu.fmu, broken, toy_fmu.identifier, toy_fmu.guid)
    result = run_host(host_exe, fmu, documented_env(), n_steps=2)
    # measured: pythonfmu 0.7 dereferences a null pointer; the host reports it and exits normally
    assert_clean_failure(
        result, 7, "fmi2_host: the FMU terminated the process with SIGSEGV during fmi2Instantiate"
    )


# ------------------------------------------------------------------ bit-exact agreement with fmpy
def test_toy_matches_fmpy_and_an_analytic_answer(host_exe: Path, toy_fmu: BuiltFmu) -> None:
    sets = {0: 3.0, 1: 0.5}  # k, x0
    result = run_host(host_exe, toy_fmu, documented_env(), sets=sets)
    assert result.returncode == 0, result.stderr
    rows = parse_rows(result.stdout)
    assert rows == fmpy_rows(toy_fmu, sets=sets)
    # independent check: u_k = k/4, x_n = x0 + h sum_{k<n} k u_k, y_n = k u_{n-1}
    h, n = rows[1][0], len(rows) - 1
    assert rows[-1][1] == pytest.approx(3.0 * 0.25 * (n - 1))
    assert rows[-1][2] == pytest.approx(0.5 + 3.0 * 0.25 * h * n * (n - 1) / 2, rel=1e-12)
    # the FMU ran on the interpreter and packages of the documented environment
    env = host_environment()
    assert f"numpy={env['PYTHONPATH']}/numpy/" in result.stderr
    assert f"os={os.path.realpath(env['PYTHONHOME'])}/lib/" in result.stderr


@pytest.mark.parametrize("name", REAL_FMUS)
def test_real_fmu_matches_fmpy(host_exe: Path, name: str, tmp_path_factory: pytest.TempPathFactory) -> None:
    fmu = real_fmu(name, tmp_path_factory)
    result = run_host(host_exe, fmu, documented_env())
    assert result.returncode == 0, result.stderr
    rows = parse_rows(result.stdout)
    assert len(rows) == N_STEPS + 1
    assert rows == fmpy_rows(fmu)


def test_rtld_global_host_needs_no_preload(host_exe: Path, toy_fmu: BuiltFmu) -> None:
    result = run_host(host_exe, toy_fmu, documented_env(LD_PRELOAD=None), "--global", n_steps=20)
    assert result.returncode == 0, result.stderr
    assert parse_rows(result.stdout) == fmpy_rows(toy_fmu, n_steps=20)


# ------------------------------------------------------------------ without the environment
def test_unpatched_binary_does_not_load(host_exe: Path, toy_unpatched: BuiltFmu) -> None:
    result = run_host(host_exe, toy_unpatched, documented_env(LD_PRELOAD=None), n_steps=5)
    assert_clean_failure(result, 3, "fmi2_host: dlopen failed:", "undefined symbol: _Py_NoneStruct")


def test_unpatched_binary_loads_with_preload(host_exe: Path, toy_unpatched: BuiltFmu) -> None:
    result = run_host(host_exe, toy_unpatched, documented_env(), n_steps=5)
    assert result.returncode == 0, result.stderr


def test_without_preload_numpy_extensions_fail(host_exe: Path, toy_fmu: BuiltFmu) -> None:
    result = run_host(host_exe, toy_fmu, documented_env(LD_PRELOAD=None), n_steps=5)
    assert_clean_failure(result, 5, "Importing the numpy C-extensions failed", "undefined symbol: Py",
                         "fmi2_host: fmi2Instantiate returned NULL")


def test_bad_pythonhome_is_a_fatal_python_error(host_exe: Path, toy_fmu: BuiltFmu, tmp_path: Path) -> None:
    result = run_host(host_exe, toy_fmu, documented_env(PYTHONHOME=str(tmp_path / "none")), n_steps=5)
    assert_clean_failure(result, 1, "Fatal Python error: init_fs_encoding",
                         "ModuleNotFoundError: No module named 'encodings'")


def test_without_pythonhome_the_python3_on_path_decides(
    host_exe: Path, toy_fmu: BuiltFmu, tmp_path: Path
) -> None:
    """pythonfmu calls Py_Initialize without a program name: the home is found from `python3`
    on PATH. A python3 whose prefix has a landmark but no stdlib breaks the FMU."""
    fake = tmp_path / "fakepython"
    (fake / "bin").mkdir(parents=True)
    (fake / "bin" / "python3").write_text("#!/bin/sh\n")
    (fake / "bin" / "python3").chmod(0o755)
    (fake / "lib" / f"python{sys.version_info[0]}.{sys.version_info[1]}").mkdir(parents=True)
    (fake / "lib" / f"python{sys.version_info[0]}.{sys.version_info[1]}" / "os.py").write_text("")
    env = documented_env(PYTHONHOME=None, PATH=f"{fake / 'bin'}:/usr/bin:/bin")
    result = run_host(host_exe, toy_fmu, env, n_steps=5)
    assert_clean_failure(result, 1, "Fatal Python error: init_fs_encoding",
                         "No module named 'encodings'", f"sys.prefix = '{fake}'")
    # with PYTHONHOME the same PATH is harmless
    result = run_host(host_exe, toy_fmu, documented_env(PATH=env["PATH"]), n_steps=5)
    assert result.returncode == 0, result.stderr


def test_without_pythonpath_numpy_is_not_the_venvs(host_exe: Path, toy_fmu: BuiltFmu) -> None:
    env = documented_env(PYTHONPATH=None)
    result = run_host(host_exe, toy_fmu, env, n_steps=5)
    venv_numpy = f"numpy={host_environment()['PYTHONPATH']}/numpy/"
    if result.returncode == 0:  # the base interpreter happens to have numpy (this machine)
        assert "toy-env numpy=" in result.stderr and venv_numpy not in result.stderr
    else:
        assert_clean_failure(result, 5, "No module named 'numpy'")


def test_no_rpath_binary_takes_libpython_from_the_library_path(
    host_exe: Path, toy_no_rpath: BuiltFmu
) -> None:
    """Without RUNPATH the binary's libpython comes from LD_LIBRARY_PATH; without that, from the
    system library directories: another build of Python (or none: a dlopen error)."""
    ours = os.path.realpath(Path(host_environment()["LD_PRELOAD"]))
    result = run_host(host_exe, toy_no_rpath, documented_env(LD_PRELOAD=None), "--global", n_steps=5)
    assert result.returncode == 0, result.stderr
    assert f"libpython={ours}" in result.stderr
    result = run_host(host_exe, toy_no_rpath, documented_env(LD_PRELOAD=None, LD_LIBRARY_PATH=None),
                      "--global", n_steps=5)
    if result.returncode == 3:
        assert_clean_failure(result, 3, "fmi2_host: dlopen failed:", "libpython")
    else:
        assert f"libpython={ours}" not in result.stderr, "the system loader found our libpython"


def test_rpath_binary_needs_no_library_path(host_exe: Path, toy_fmu: BuiltFmu) -> None:
    ours = os.path.realpath(Path(host_environment()["LD_PRELOAD"]))
    result = run_host(host_exe, toy_fmu, documented_env(LD_PRELOAD=None, LD_LIBRARY_PATH=None),
                      "--global", n_steps=5)
    assert result.returncode == 0, result.stderr
    assert f"libpython={ours}" in result.stderr
