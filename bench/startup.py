"""Start-up of `harness run` in a new process, with the extraction cache cold, warm and off.

    .venv/bin/python bench/startup.py [--archive build/ssp/step_force_ff.ssp] [--repeat 5]
                                      [--harness .venv/bin/harness]

Each configuration runs `harness run <archive> --quiet --stop-time 0.01` (100 steps of 1e-4 s, a
few tens of milliseconds of stepping) as a subprocess, `--repeat` times interleaved; printed: the
median wall time and CPU time (user + system) of the whole process.

* `cold`: a new, empty extraction cache (`STEWART_COSIM_CACHE` set to a fresh folder): every FMU
  extracted and compiled to bytecode, every modelDescription validated;
* `warm`: the same cache used again (what a second `harness run` pays);
* `off`: `STEWART_COSIM_CACHE=off`, extraction into the run's temporary folder (as before the cache).

numba's own cache (fmus/platform_dynamics/kernels.py, `NUMBA_CACHE_DIR`) is left as it is: warm
after the first run of a build. Another `--harness` (e.g. that of another checkout) can be timed
the same way for a before/after comparison; its `warm` and `cold` then only differ if it has the cache.

`--phases` (warm cache) also prints where one warm run's wall time goes, measured in a child
process of `--python` (default this checkout's .venv; its `harness` package is the one timed):
interpreter start, `import harness.cli`, archive read and checks (`prepare`), each component's
FMU load and instantiation (its first instance of an FMU type imports that FMU's bundled modules),
initialisation, stepping, terminate, the CSV commit and the summary; and numba's cache loads (each
kernel's `load_overload`; the first also sets up numba's compilation target).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# run by `--phases` in a child `python -c`, argv: archive output; prints "phase<TAB>seconds" lines
_PHASES_CHILD = r"""
import sys, time
T0 = time.perf_counter()
rows = []
def timed(owner, attr, label):
    inner = getattr(owner, attr)
    def wrapper(*a, **k):
        t = time.perf_counter()
        try:
            return inner(*a, **k)
        finally:
            rows.append((label(a) if callable(label) else label, time.perf_counter() - t))
    setattr(owner, attr, wrapper)
import harness.cli
rows.append(("import harness.cli", time.perf_counter() - T0))
t = time.perf_counter()
import harness.run, harness.fmu, harness.master.execution as ex, harness.recorder as rec
rows.append(("import harness.run (main imports it for `run`)", time.perf_counter() - t))
timed(harness.run, "prepare", "archive read + checks (prepare)")
timed(harness.fmu.FmuSlave, "__init__", lambda a: "FMU load + instantiate: " + a[1])
timed(ex.Execution, "initialize", "initialize (all components)")
timed(ex.Execution, "run", "run (stepping)")
timed(ex.Execution, "terminate", "terminate")
timed(rec.Recorder, "commit", "CSV commit")
try:
    import numba.core.caching as nc
    def kernel(a):
        name = a[0]._name  # "<function f at 0x...>"
        return "  numba cache load: " + (name.split()[1] if name.startswith("<function") else name)
    timed(nc.Cache, "load_overload", kernel)
except ImportError:
    pass
timed(harness.cli, "main", "harness.cli.main (less the import above)")
sys.argv = ["harness", "run", sys.argv[1], "--quiet", "--stop-time", "0.01", "--output", sys.argv[2]]
try:
    harness.cli.entry()  # as the console script does (its exit counted in "interpreter start + exit")
finally:
    rows.append(("child script, start to end", time.perf_counter() - T0))
    for name, sec in rows:
        print(f"{name}\t{sec:.4f}")
"""


def phases(python: str, archive: Path, output: Path, env: dict[str, str]) -> list[tuple[str, float]]:
    """One warm run in a child `python`, its phases and their wall times (s), plus the interpreter
    start (the child's wall time less what it measured itself)."""
    t0 = time.perf_counter()
    out = subprocess.run([python, "-c", _PHASES_CHILD, str(archive), str(output)], env=env, check=True,
                         capture_output=True, text=True).stdout
    wall = time.perf_counter() - t0
    pairs = (line.rsplit("\t", 1) for line in out.splitlines() if "\t" in line)
    rows = [(name, float(sec)) for name, sec in pairs]
    inside = dict(rows).get("child script, start to end", 0.0)
    return [("whole process (wall)", wall), ("interpreter start + exit", wall - inside), *rows]


def _once(command: list[str], env: dict[str, str]) -> tuple[float, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--archive", type=Path, default=REPO / "build" / "ssp" / "step_force_ff.ssp")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--harness", default=str(REPO / ".venv" / "bin" / "harness"))
    ap.add_argument("--phases", action="store_true", help="also print the phases of one warm run")
    ap.add_argument("--python", default=str(REPO / ".venv" / "bin" / "python"),
                    help="the interpreter of the --phases run (default this checkout's .venv)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="startup_") as tmp:
        output = Path(tmp) / "out.csv"
        command = [args.harness, "run", str(args.archive), "--quiet", "--stop-time", "0.01",
                   "--output", str(output)]
        warm_cache = Path(tmp) / "warm"
        _once(command, {**os.environ, "STEWART_COSIM_CACHE": str(warm_cache)})  # fills it (and numba's)
        times: dict[str, list[tuple[float, float]]] = {"cold": [], "warm": [], "off": []}
        for i in range(args.repeat):
            envs = {
                "cold": {**os.environ, "STEWART_COSIM_CACHE": str(Path(tmp) / f"cold{i}")},
                "warm": {**os.environ, "STEWART_COSIM_CACHE": str(warm_cache)},
                "off": {**os.environ, "STEWART_COSIM_CACHE": "off"},
            }
            for name, env in envs.items():
                times[name].append(_once(command, env))
        if args.phases:
            warm_env = {**os.environ, "STEWART_COSIM_CACHE": str(warm_cache)}
            rows = phases(args.python, args.archive, output, warm_env)
    print(f"{' '.join(command[:2])} {args.archive.name} --stop-time 0.01, median of {args.repeat}:")
    for name, runs in times.items():
        wall = statistics.median(w for w, _ in runs)
        cpu = statistics.median(c for _, c in runs)
        print(f"  {name:<5} wall {wall:6.3f} s   cpu {cpu:6.3f} s")
    if args.phases:
        print("phases of one warm run (wall):")
        for name, sec in rows:
            print(f"  {name:<48} {sec:7.3f} s")
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
