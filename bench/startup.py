"""Start-up of `harness run` in a new process, with the extraction cache cold, warm and off.

    .venv/bin/python bench/startup.py [--archive build/ssp/step_force_ff.ssp] [--stop-time 0.01]
                                      [--repeat 5] [--harness .venv/bin/harness]
                                      [--phases [--vs-python /work/main/.venv/bin/python]]

Each configuration runs `harness run <archive> --quiet --stop-time <t>` (default 0.01 s: 100 steps of
1e-4 s, a few tens of milliseconds of stepping) as a subprocess, `--repeat` times interleaved;
printed: the median wall time and CPU time (user + system) of the whole process.

* `cold`: a new, empty extraction cache (`STEWART_COSIM_CACHE` set to a fresh folder): every FMU
  extracted and compiled to bytecode, every modelDescription validated;
* `warm`: the same cache used again (what a second `harness run` pays);
* `off`: `STEWART_COSIM_CACHE=off`, extraction into the run's temporary folder (as before the cache).

numba's own cache (fmus/common/jit.py, `NUMBA_CACHE_DIR`) is left as it is: warm after the first
run of a build. Another `--harness` (e.g. that of another checkout) can be timed the same way.

`--phases` (warm cache) also prints where a warm run's wall and CPU time go (median of `--repeat`
runs), measured in a child process of `--python` (default this checkout's .venv; its `harness`
package is the one timed) that starts as the console script does (`import harness.cli`, then
`entry()`; the other modules are timed by an import hook when the run first needs them): interpreter
start and exit, the imports of harness.cli, harness.run, numba, fmpy and scipy.linalg, archive read
and checks (`prepare`), each component's FMU load and instantiation (its first instance of an FMU
type imports that FMU's bundled modules), initialisation, stepping, terminate, the CSV commit; and
numba's cache loads (each kernel's `load_overload`; the first also sets up numba's compilation
target, which imports scipy.linalg). `--vs-python` times another checkout's interpreter the same
way, interleaved, on that checkout's own build of the archive, in a second pair of columns.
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

# run by `--phases` in a child `python -c`, argv: archive output stop_time; prints
# "phase<TAB>wall s<TAB>cpu s" lines. As the console script: `import harness.cli`, then `entry()`;
# the other modules are timed through an import hook when the run imports them (not earlier).
_PHASES_CHILD = r"""
import sys, time
def clock():
    return time.perf_counter(), time.process_time()
T0 = clock()
rows = []
def timed(owner, attr, label):
    inner = getattr(owner, attr)
    def wrapper(*a, **k):
        w, c = clock()
        try:
            return inner(*a, **k)
        finally:
            rows.append((label(a) if callable(label) else label, time.perf_counter() - w,
                         time.process_time() - c))
    setattr(owner, attr, wrapper)
def kernel(a):
    name = a[0]._name  # "<function f at 0x...>"
    return "  numba cache load: " + (name.split()[1] if name.startswith("<function") else name)
PATCHES = {
    "harness.run": lambda m: timed(m, "prepare", "archive read + checks (prepare)"),
    "harness.fmu": lambda m: timed(m.FmuSlave, "__init__", lambda a: "FMU load + instantiate: " + a[1]),
    "harness.master.execution": lambda m: (timed(m.Execution, "initialize", "initialize (all components)"),
                                           timed(m.Execution, "run", "run (stepping)"),
                                           timed(m.Execution, "terminate", "terminate")),
    "harness.recorder": lambda m: timed(m.Recorder, "commit", "CSV commit"),
    "numba.core.caching": lambda m: timed(m.Cache, "load_overload", kernel),
}
TIMED_IMPORTS = ("harness.run", "numba", "fmpy", "scipy.linalg")
class Hook:
    def find_spec(self, name, path, target=None):
        if name not in PATCHES and name not in TIMED_IMPORTS:
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(name, path, target)
            if spec is not None:
                break
        else:
            return None
        inner = spec.loader.exec_module
        def exec_module(module):
            w, c = clock()
            inner(module)
            if name in TIMED_IMPORTS:
                rows.append(("import " + name + " (when first needed)", time.perf_counter() - w,
                             time.process_time() - c))
            if name in PATCHES:
                PATCHES[name](module)
        spec.loader.exec_module = exec_module
        return spec
sys.meta_path.insert(0, Hook())
import harness.cli
rows.append(("import harness.cli", time.perf_counter() - T0[0], time.process_time() - T0[1]))
timed(harness.cli, "main", "harness.cli.main")
sys.argv = ["harness", "run", sys.argv[1], "--quiet", "--stop-time", sys.argv[3], "--output", sys.argv[2]]
try:
    harness.cli.entry()  # as the console script does (its exit counted in "interpreter start + exit")
finally:
    rows.append(("child script, start to end", time.perf_counter() - T0[0], time.process_time() - T0[1]))
    for name, wall, cpu in rows:
        print(f"{name}\t{wall:.4f}\t{cpu:.4f}")
"""

Row = tuple[str, float, float]  # phase, wall s, cpu s


def phases(python: str, archive: Path, output: Path, env: dict[str, str], stop_time: str) -> list[Row]:
    """One warm run in a child `python`, its phases and their wall and CPU times (s), plus the
    interpreter start and exit (the child's wall and CPU time less what it measured itself)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    # -P: not the current folder first on sys.path (as the console script, whose folder is .venv/bin):
    # `python` imports its own checkout's harness
    out = subprocess.run([python, "-P", "-c", _PHASES_CHILD, str(archive.absolute()), str(output), stop_time],
                         env=env, check=True, capture_output=True, text=True).stdout
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    rows = []
    for line in out.splitlines():
        fields = line.split("\t")
        if len(fields) == 3:
            rows.append((fields[0], float(fields[1]), float(fields[2])))
    inside = {name: (w, c) for name, w, c in rows}.get("child script, start to end", (0.0, 0.0))
    return [("whole process", wall, cpu), ("interpreter start + exit", wall - inside[0], cpu - inside[1]),
            *rows]


def median_phases(runs: list[list[Row]]) -> dict[str, tuple[float, float]]:
    """Per phase (in the order of the first run), the median wall and CPU time over `runs`."""
    names = list(dict.fromkeys(name for run in runs for name, _, _ in run))
    out = {}
    for name in names:
        walls = [w for run in runs for n, w, _ in run if n == name]
        cpus = [c for run in runs for n, _, c in run if n == name]
        out[name] = (statistics.median(walls), statistics.median(cpus))
    return out


def _once(command: list[str], env: dict[str, str]) -> tuple[float, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def _vs_archive(vs_python: str, archive: Path) -> Path:
    """The baseline's own build of the archive (`<its checkout>/build/ssp/<name>`, its FMUs carry its
    FMU-side code), when `vs_python` is `<checkout>/.venv/bin/python` and that file exists."""
    candidate = Path(vs_python).absolute().parents[2] / "build" / "ssp" / archive.name
    return candidate if candidate.is_file() else archive


def _print_phases(this: dict[str, tuple[float, float]], other: dict[str, tuple[float, float]] | None,
                  vs_label: str) -> None:
    head = f"  {'phase':<52} {'wall s':>7} {'cpu s':>7}"
    if other is not None:
        head += f"   {vs_label + ' wall':>12} {'cpu':>7}"
    print(head)
    for name in list(dict.fromkeys([*this, *(other or {})])):
        wall, cpu = this.get(name, (float("nan"), float("nan")))
        line = f"  {name:<52} {wall:7.3f} {cpu:7.3f}"
        if other is not None:
            ow, oc = other.get(name, (float("nan"), float("nan")))
            line += f"   {ow:12.3f} {oc:7.3f}"
        print(line)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--archive", type=Path, default=REPO / "build" / "ssp" / "step_force_ff.ssp")
    ap.add_argument("--stop-time", default="0.01", help="the run's --stop-time (default 0.01 s)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--harness", default=str(REPO / ".venv" / "bin" / "harness"))
    ap.add_argument("--phases", action="store_true",
                    help="also print the phases of a warm run (median of --repeat runs)")
    ap.add_argument("--python", default=str(REPO / ".venv" / "bin" / "python"),
                    help="the interpreter of the --phases run (default this checkout's .venv)")
    ap.add_argument("--vs-python", help="with --phases: also time this interpreter's harness (another "
                    "checkout's .venv/bin/python, runs interleaved), on its checkout's build of the archive")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="startup_") as tmp:
        output = Path(tmp) / "out.csv"
        command = [args.harness, "run", str(args.archive), "--quiet", "--stop-time", args.stop_time,
                   "--output", str(output)]
        warm_cache = Path(tmp) / "warm"
        warm_env = {**os.environ, "STEWART_COSIM_CACHE": str(warm_cache)}
        _once(command, warm_env)  # fills it (and numba's)
        times: dict[str, list[tuple[float, float]]] = {"cold": [], "warm": [], "off": []}
        for i in range(args.repeat):
            envs = {
                "cold": {**os.environ, "STEWART_COSIM_CACHE": str(Path(tmp) / f"cold{i}")},
                "warm": warm_env,
                "off": {**os.environ, "STEWART_COSIM_CACHE": "off"},
            }
            for name, env in envs.items():
                times[name].append(_once(command, env))
        these: list[list[Row]] = []
        others: list[list[Row]] = []
        if args.phases:
            vs_archive = _vs_archive(args.vs_python, args.archive) if args.vs_python else None
            if args.vs_python:
                phases(args.vs_python, vs_archive, output, warm_env, args.stop_time)  # its caches warm
            for _ in range(args.repeat):
                these.append(phases(args.python, args.archive, output, warm_env, args.stop_time))
                if args.vs_python:
                    others.append(phases(args.vs_python, vs_archive, output, warm_env, args.stop_time))
    print(f"{' '.join(command[:2])} {args.archive.name} --stop-time {args.stop_time}, "
          f"median of {args.repeat}:")
    for name, runs in times.items():
        wall = statistics.median(w for w, _ in runs)
        cpu = statistics.median(c for _, c in runs)
        print(f"  {name:<5} wall {wall:6.3f} s   cpu {cpu:6.3f} s")
    if args.phases:
        print(f"phases of a warm run, median of {args.repeat} ({args.python}"
              + (f"; vs {args.vs_python} on {vs_archive})" if args.vs_python else ")"))
        _print_phases(median_phases(these), median_phases(others) if others else None, "vs")
    no_bytecode = not any((REPO / "harness" / "__pycache__").glob("cli.*.pyc"))
    if os.environ.get("PYTHONDONTWRITEBYTECODE") and no_bytecode:
        print("note: PYTHONDONTWRITEBYTECODE is set and the checkout has no bytecode: every run compiles "
              "harness/ and the host's fmus/ modules from source (~50 ms; `python -m compileall -q harness "
              "fmus` writes it once; the FMUs' own code has bytecode in the extraction cache)")
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
