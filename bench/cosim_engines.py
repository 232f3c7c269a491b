"""Other engines on the same archive and step, each in its own process: libcosim (libcosimpy) and Ecos
(ecospy). Both step every component from the previous communication point's values (Jacobi) and record
nothing here (no observer, no listener). Three times each: the whole process (Python's start, the
engine's import, loading, instantiating, initialising, stepping, terminating: what a user waits for,
timed from outside as `harness run`'s process is), the set-up (load and instantiate; Ecos: and
initialise) and the stepping (libcosim: its first call initialises).

`run_libcosim` / `run_ecos` return an `EngineTime` or a one-line reason why the engine could not run
(not installed, failed, timed out), which the bench prints instead of the figure.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
import zipfile
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

TIMEOUT = 1800.0

_LIBCOSIM = r"""
import sys, time
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
log_output_level(CosimLogLevel.ERROR)
folder, stop, step = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
t0 = time.perf_counter()
ex = CosimExecution.from_ssp_file(ssp_path=folder, step_size=int(round(step * 1e9)))
t1 = time.perf_counter()
ok = ex.simulate_until(target_time=int(round(stop * 1e9)))
t2 = time.perf_counter()
print("BENCH", repr(t1 - t0), repr(t2 - t1), ok, flush=True)
"""

# Ecos's shared library needs libtbb.so.12 (pip tbb), not on the library path: loaded first by hand
# (as tests/e2e/ecos_run.py does).
_ECOS = r"""
import ctypes, sys, time
from importlib.metadata import distribution
lib = next(f for f in distribution("tbb").files if f.name == "libtbb.so.12")
ctypes.CDLL(str(lib.locate()), mode=ctypes.RTLD_GLOBAL)
from ecospy import EcosLib, EcosSimulation
EcosLib.set_log_level("err")
archive, stop, step, parameter_set = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
t0 = time.perf_counter()
sim = EcosSimulation(step_size=step, ssp_path=archive)
sim.init(parameter_set=parameter_set)
t1 = time.perf_counter()
sim.step(round(stop / step))
t2 = time.perf_counter()
print("BENCH", repr(t1 - t0), repr(t2 - t1), True, flush=True)
sim.terminate()
sim.free()
"""


@dataclass(frozen=True)
class EngineTime:
    setup: float  # s: loading the archive and instantiating (Ecos: and initialising)
    wall: float  # s: stepping from the start to the stop time
    process: float  # s: the whole process, timed from outside


def _missing(*packages: str) -> str | None:
    for package in packages:
        try:
            distribution(package)
        except PackageNotFoundError:
            return f"pip {package} not installed (the test extra installs it)"
    return None


def _run(script: str, args: list[str]) -> EngineTime | str:
    # as `harness run` sets for itself (harness/cli.py): our FMUs' small LAPACK calls (the
    # servovalve's 2x2 expm) are ~100x slower with OpenBLAS's worker threads
    env = {**os.environ, "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "1")}
    t0 = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True,
                              timeout=TIMEOUT, env=env)
    except subprocess.TimeoutExpired:
        return f"timed out after {TIMEOUT:g} s"
    process = time.perf_counter() - t0
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("BENCH ")]
    if not lines:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or [f"exit {proc.returncode}"]
        return f"failed: {tail[0][:200]}"
    _, setup, wall, ok = lines[-1].split()
    if ok != "True":
        return "simulate_until returned False"
    return EngineTime(float(setup), float(wall), process)


def run_libcosim(archive: Path, stop: float, step: float) -> EngineTime | str:
    why = _missing("libcosimpy")
    if why:
        return why
    with tempfile.TemporaryDirectory(prefix="bench_libcosim_") as tmp:
        folder = Path(tmp) / "ssp"
        with zipfile.ZipFile(archive) as zf:
            zf.extractall(folder)
        return _run(_LIBCOSIM, [str(folder), repr(stop), repr(step)])


def run_ecos(archive: Path, stop: float, step: float) -> EngineTime | str:
    why = _missing("ecospy", "tbb")
    if why:
        return why
    from buildtools.ssp_write import PARAMETER_SET_NAME

    return _run(_ECOS, [str(archive), repr(stop), repr(step), PARAMETER_SET_NAME])
