"""Which Python an FMU runs on in a host without Python (fmus/export/fmi2_runtime.h: the order), and
the one-line refusals when none is usable: the C importer with a controlled environment, real
interpreters and small fake ones (a shell script that answers resources/fmi2_probe.py as told)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from host_support import BuiltFmu, cpython
from test_fmi2_host import assert_clean_failure, broken_copy, fmpy_rows, parse_rows, run_host

VARIABLE = "STEWART_FMU_PYTHON"
GONE = "/nonexistent/venv/bin/python"


def supported(fmu: BuiltFmu) -> str:
    """'3.11, 3.12, 3.13': the versions whose bridge the FMU carries."""
    minors = sorted(int(p.name[len("fmi2_python3"):-3]) for p in
                    (fmu.unzipped / "binaries" / "linux64").glob("fmi2_python3*.so"))
    return ", ".join(f"3.{m}" for m in minors)


def fake_python(folder: Path, name: str, **answer: str) -> Path:
    """An executable `folder/name` that answers the probe like this interpreter, with `answer`'s
    keys replaced (`path` may hold several paths separated by ';')."""
    from fmus.export.fmi2_probe import facts

    folder.mkdir(parents=True, exist_ok=True)
    lines = []
    for key, value in facts():
        if key in answer:
            if key == "path" and any(ln.startswith("path=") for ln in lines):
                continue
            lines += [f"{key}={v}" for v in answer[key].split(";")]
        else:
            lines.append(f"{key}={value}")
    exe = folder / name
    quoted = " ".join("'" + line.replace("'", "'\\''") + "'" for line in [*lines, "end=1"])
    exe.write_text(f"#!/bin/sh\nprintf '%s\\n' {quoted}\n")  # a shell builtin: no PATH needed
    exe.chmod(0o755)
    return exe


def without_build_python(toy_fmu: BuiltFmu, tmp_path: Path) -> BuiltFmu:
    """The toy FMU whose build interpreter is gone (as on another machine)."""
    return broken_copy(toy_fmu, tmp_path, executable=GONE)


def link(folder: Path, name: str, target: str) -> Path:
    """`folder/name` runs the interpreter `target` as itself. A script that execs it, not a symlink:
    a symlinked venv python outside its venv is the base interpreter, without the venv's packages."""
    folder.mkdir(parents=True, exist_ok=True)
    exe = folder / name
    exe.write_text("#!/bin/sh\nexec '" + target.replace("'", "'\\''") + "' \"$@\"\n")
    exe.chmod(0o755)
    return folder


# ------------------------------------------------------------------ the order
def test_the_variable_naming_a_venv_folder_comes_first(host_exe: Path, toy_fmu: BuiltFmu,
                                                       tmp_path: Path) -> None:
    fmu = without_build_python(toy_fmu, tmp_path)
    result = run_host(host_exe, fmu, env={"PATH": "/usr/bin:/bin", VARIABLE: sys.prefix}, n_steps=20)
    assert result.returncode == 0, result.stderr
    assert f"{VARIABLE} names it" in result.stderr
    assert parse_rows(result.stdout) == fmpy_rows(toy_fmu, n_steps=20)


def test_an_unusable_variable_is_refused_not_passed_over(host_exe: Path, toy_fmu: BuiltFmu) -> None:
    result = run_host(host_exe, toy_fmu, env={"PATH": "/usr/bin:/bin", VARIABLE: "/nonexistent"}, n_steps=2)
    assert_clean_failure(result, 5, f"fmi2Instantiate: {VARIABLE}=/nonexistent is not usable",
                         "/nonexistent: No such file or directory", "fmi2Instantiate returned NULL")


def test_python3_on_path_when_the_build_interpreter_is_gone(host_exe: Path, toy_fmu: BuiltFmu,
                                                            tmp_path: Path) -> None:
    fmu = without_build_python(toy_fmu, tmp_path)
    bin_dir = link(tmp_path / "bin", "python3", sys.executable)
    result = run_host(host_exe, fmu, env={"PATH": f"{bin_dir}:/usr/bin:/bin"}, n_steps=20)
    assert result.returncode == 0, result.stderr
    assert (f"the first python3 on PATH ({VARIABLE} unset; the build's interpreter {GONE}: "
            "No such file or directory)") in result.stderr
    assert parse_rows(result.stdout) == fmpy_rows(toy_fmu, n_steps=20)


def test_an_unsupported_python3_is_passed_over_for_python3_x(host_exe: Path, toy_fmu: BuiltFmu,
                                                             tmp_path: Path) -> None:
    fmu = without_build_python(toy_fmu, tmp_path)
    bin_dir = tmp_path / "bin"
    fake_python(bin_dir, "python3", version="3.10", release="3.10.9")
    link(bin_dir, f"python3.{sys.version_info[1]}", sys.executable)
    result = run_host(host_exe, fmu, env={"PATH": str(bin_dir)}, n_steps=5)
    assert result.returncode == 0, result.stderr
    newer = "".join(f"; no python3.{m} on PATH" for m in range(40, sys.version_info[1], -1)
                    if f"3.{m}" in supported(fmu).split(", "))
    assert (f"the first python3.{sys.version_info[1]} on PATH ({VARIABLE} unset; the build's interpreter "
            f"{GONE}: No such file or directory; python3 on PATH: {bin_dir}/python3 is Python 3.10.9: "
            f"this FMU supports CPython {supported(fmu)}{newer})") in result.stderr


# ------------------------------------------------------------------ refusals, never a crash
def test_no_python_at_all_is_a_null_instance_saying_what_to_install(host_exe: Path, toy_fmu: BuiltFmu,
                                                                    tmp_path: Path) -> None:
    fmu = without_build_python(toy_fmu, tmp_path)
    (tmp_path / "empty").mkdir()
    result = run_host(host_exe, fmu, env={"PATH": str(tmp_path / "empty")}, n_steps=2)
    assert_clean_failure(result, 5, "fmi2Instantiate: no usable Python found", "no python3 on PATH",
                         f"install CPython {supported(fmu)} with a shared libpython, or set {VARIABLE}",
                         "fmi2Instantiate returned NULL")


@pytest.mark.parametrize(("answer", "message"), [
    ({"version": "3.10", "release": "3.10.9"}, "is Python 3.10.9: this FMU supports CPython {supported}"),
    ({"implementation": "pypy"}, "is pypy, not CPython"),
    ({"free_threaded": "1"}, "is a free-threaded build (not supported)"),
    ({"libpython": ""}, "has no shared libpython"),
    ({"libpython": "/nonexistent/libpython3.11.so.1.0"}, "cannot load the Python runtime of"),
    ({"path": "{empty}"}, "the embedded Python did not start: no standard library"),
])
def test_an_unusable_interpreter_is_a_one_line_refusal(host_exe: Path, toy_fmu: BuiltFmu, tmp_path: Path,
                                                       answer: dict[str, str], message: str) -> None:
    (tmp_path / "empty").mkdir()
    answer = {k: v.format(empty=tmp_path / "empty") for k, v in answer.items()}
    exe = fake_python(tmp_path / "fake" / "bin", "python3", **answer)
    result = run_host(host_exe, toy_fmu, env={"PATH": "/usr/bin:/bin", VARIABLE: str(exe)}, n_steps=2)
    assert_clean_failure(result, 5, message.format(supported=supported(toy_fmu)),
                         "fmi2Instantiate returned NULL")
    refusal = [ln for ln in result.stderr.splitlines() if "fmi2Instantiate:" in ln]
    assert len(refusal) == 1, result.stderr


def test_an_interpreter_that_fails_to_answer_is_named(host_exe: Path, toy_fmu: BuiltFmu,
                                                      tmp_path: Path) -> None:
    exe = tmp_path / "python3"
    exe.write_text("#!/bin/sh\nexit 3\n")
    exe.chmod(0o755)
    result = run_host(host_exe, toy_fmu, env={"PATH": "/usr/bin:/bin", VARIABLE: str(exe)}, n_steps=2)
    assert_clean_failure(result, 5, f"{exe} does not run (exit status 3)")


def test_a_python_host_of_an_unsupported_version_is_refused_in_one_line(toy_fmu: BuiltFmu) -> None:
    """A host running a Python the FMU has no bridge for (here 3.10, where one is installed)."""
    from buildtools.fmi_export import SUPPORTED_MINORS

    others = [exe for exe in map(cpython, range(10, 7, -1)) if exe]
    if not others:
        pytest.skip(f"no CPython older than 3.{min(SUPPORTED_MINORS)} on this machine")
    script = """
import ctypes, sys
lib = ctypes.CDLL(sys.argv[1])
LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                          ctypes.c_char_p, ctypes.c_char_p)
def log(env, name, status, category, fmt, arg):
    print(category.decode(), (arg if fmt == b"%s" else fmt).decode())
class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocate", ctypes.c_void_p), ("free", ctypes.c_void_p),
                ("step_finished", ctypes.c_void_p), ("env", ctypes.c_void_p)]
callbacks = Callbacks(LOGGER(log), None, None, None, None)
lib.fmi2Instantiate.restype = ctypes.c_void_p
c = lib.fmi2Instantiate(b"i", 1, sys.argv[2].encode(), ("file://" + sys.argv[3]).encode(),
                        ctypes.byref(callbacks), 0, 0)
print("instance", c)
"""
    binary = toy_fmu.unzipped / "binaries" / "linux64" / f"{toy_fmu.identifier}.so"
    result = subprocess.run([others[0], "-c", script, str(binary), toy_fmu.guid,
                             str(toy_fmu.unzipped / "resources")], capture_output=True, text=True, timeout=60,
                            env={"PATH": os.environ.get("PATH", "/usr/bin:/bin")})
    assert result.returncode == 0, result.stderr
    refusal, instance = result.stdout.splitlines()
    assert refusal.startswith("logStatusError fmi2Instantiate: the host process runs Python 3."), refusal
    assert refusal.endswith(f": this FMU supports CPython {supported(toy_fmu)}"), refusal
    assert instance == "instance None"
