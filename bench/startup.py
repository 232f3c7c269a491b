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
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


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
    print(f"{' '.join(command[:2])} {args.archive.name} --stop-time 0.01, median of {args.repeat}:")
    for name, runs in times.items():
        wall = statistics.median(w for w, _ in runs)
        cpu = statistics.median(c for _, c in runs)
        print(f"  {name:<5} wall {wall:6.3f} s   cpu {cpu:6.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
