"""Co-simulation speed on the paper's move at each scenario's default step: where the wall time goes.

    .venv/bin/python bench/cosim.py [--scenarios step_force step_rate] [--archives build/ssp]
                                    [--stop-time T] [--no-libcosim] [--no-monolithic]

Per scenario, printed:

* `harness run` (run_scenario, Gauss-Seidel, every output recorded, as the CLI does): wall time and
  real-time factor (wall / simulated time), uninstrumented, for the first run in the process (what
  the CLI pays: the FMUs' Python imports and JIT) and a second, warm one;
* the same run instrumented (every fmi2DoStep / fmi2Get* / fmi2Set* call of the master timed per
  FMU type, and the CSV recorder's sampling): the share of the wall time inside each FMU type,
  in the recorder, and in the master itself (the rest: value transfer, scheduling, observers'
  plumbing, Python loop);
* the master's own cost per step with zero-cost components (`bench.overhead`), for reference;
* libcosim (libcosimpy, in a subprocess) on the same archive at the same step: wall time of
  simulate_until (no observer);
* the monolithic reference (studies.monolithic, Radau rtol 1e-9): integration wall time.

Targets: real-time factor at most 1, the master's own share under 10 %.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
import zipfile
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from harness import fmu as _fmu  # noqa: E402
from harness import recorder as _recorder  # noqa: E402
from harness.run import RunOptions, run_scenario  # noqa: E402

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
print(f"{t1 - t0!r} {t2 - t1!r} {ok}")
"""


class _Timers:
    """Accumulated seconds per bucket while installed (monkeypatches harness.fmu and the recorder)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self._saved: list[tuple[object, str, object]] = []

    def _wrap(self, owner: object, attr: str, bucket) -> None:
        original = getattr(owner, attr)
        seconds, calls, clock = self.seconds, self.calls, time.perf_counter

        def timed(obj, *args, _orig=original):
            key = bucket(obj)
            t0 = clock()
            try:
                return _orig(obj, *args)
            finally:
                seconds[key] += clock() - t0
                calls[key] += 1

        self._saved.append((owner, attr, original))
        setattr(owner, attr, timed)

    def install(self) -> None:
        self._wrap(_fmu.FmuSlave, "do_step", lambda s: s.model.model_name)
        self._wrap(_fmu._Block, "read", lambda b: b._slave.model.model_name)
        self._wrap(_fmu._Block, "write", lambda b: b._slave.model.model_name)
        self._wrap(_recorder.CsvRecorder, "sample", lambda r: "(recorder)")

    def remove(self) -> None:
        for owner, attr, original in reversed(self._saved):
            setattr(owner, attr, original)
        self._saved.clear()


def _wrapper_cost(n: int = 200_000) -> float:
    """Seconds the timing wrapper itself adds per call (subtracted from the buckets' sums)."""

    class Probe:
        def f(self) -> None:
            pass

    timers = _Timers()
    plain = Probe()
    t0 = time.perf_counter()
    for _ in range(n):
        plain.f()
    bare = time.perf_counter() - t0
    timers._wrap(Probe, "f", lambda o: "probe")
    t0 = time.perf_counter()
    for _ in range(n):
        plain.f()
    wrapped = time.perf_counter() - t0
    timers.remove()
    return max(0.0, (wrapped - bare) / n)


def run_harness(archive: Path, stop: float | None, instrument: bool) -> tuple[object, _Timers | None]:
    timers = _Timers() if instrument else None
    with tempfile.TemporaryDirectory(prefix="bench_cosim_") as tmp:
        options = RunOptions(stop_time=stop, output=Path(tmp) / "out.csv", progress=False)
        if timers:
            timers.install()
        try:
            result = run_scenario(archive, options)
        finally:
            if timers:
                timers.remove()
    return result, timers


def run_libcosim(archive: Path, stop: float, step: float) -> tuple[float, float] | str:
    with tempfile.TemporaryDirectory(prefix="bench_libcosim_") as tmp:
        folder = Path(tmp) / "ssp"
        with zipfile.ZipFile(archive) as zf:
            zf.extractall(folder)
        try:
            proc = subprocess.run([sys.executable, "-c", _LIBCOSIM, str(folder), repr(stop), repr(step)],
                                  capture_output=True, text=True, timeout=3600)
        except subprocess.TimeoutExpired:
            return "timed out"
    if proc.returncode != 0:
        return f"failed: {(proc.stderr or proc.stdout).strip().splitlines()[-1:]}"
    setup, sim, ok = proc.stdout.strip().splitlines()[-1].split()
    if ok != "True":
        return "simulate_until returned False"
    return float(setup), float(sim)


def bench(name: str, archives: Path, stop: float | None, libcosim: bool, mono: bool) -> None:
    from bench.overhead import measure

    archive = archives / f"{name}.ssp"
    cold, _ = run_harness(archive, stop, instrument=False)
    plain, _ = run_harness(archive, stop, instrument=False)
    sim_time = plain.end_time - plain.start_time
    print(f"\n{name}: 0 .. {sim_time:g} s, step {plain.step:g} s ({plain.n_steps} steps), {plain.algorithm}")
    print(f"  harness run, 1st  wall {cold.wall_time:8.2f} s   real-time factor "
          f"{cold.real_time_factor:7.2f}   (first in this process: FMU imports, JIT)")
    print(f"  harness run       wall {plain.wall_time:8.2f} s   real-time factor "
          f"{plain.real_time_factor:7.2f}   ({plain.wall_time / plain.n_steps * 1e6:.0f} us per step)")
    inst, timers = run_harness(archive, stop, instrument=True)
    per_call = _wrapper_cost()
    wall = inst.wall_time
    buckets = {k: max(0.0, v - per_call * timers.calls[k]) for k, v in timers.seconds.items()}
    fmu_total = sum(v for k, v in buckets.items() if not k.startswith("("))
    master = wall - sum(buckets.values()) - per_call * sum(timers.calls.values())
    print(f"  instrumented      wall {wall:8.2f} s   (timing wrappers ~{per_call * 1e9:.0f} ns per call, "
          f"removed from the shares)")
    for key in sorted(buckets, key=buckets.get, reverse=True):
        n = timers.calls[key]
        print(f"    {key:18s} {100 * buckets[key] / wall:5.1f} %   {buckets[key]:7.2f} s   "
              f"{n:8d} calls   {buckets[key] / n * 1e6:6.1f} us per call")
    print(f"    {'master itself':18s} {100 * master / wall:5.1f} %   {master:7.2f} s   "
          f"(+ recorder: {100 * (master + buckets.get('(recorder)', 0.0)) / wall:.1f} %)")
    print(f"    {'all FMUs':18s} {100 * fmu_total / wall:5.1f} %")
    null = min(measure(5000, plain.algorithm, record=True) for _ in range(3))
    print(f"  master with zero-cost components (bench.overhead, recorder on): {null * 1e6:.1f} us per step "
          f"= {100 * null * plain.n_steps / plain.wall_time:.1f} % of the real run")
    if libcosim:
        res = run_libcosim(archive, sim_time, plain.step)
        if isinstance(res, str):
            print(f"  libcosim          {res}")
        else:
            setup, sim = res
            print(f"  libcosim          wall {sim:8.2f} s   real-time factor {sim / sim_time:7.2f}"
                  f"   (set-up {setup:.2f} s, no observer)")
    if mono:
        from studies.monolithic import MonolithicModel
        from studies.scenario_values import read_system

        t0 = time.perf_counter()
        model = MonolithicModel(read_system(archive))
        t_read = time.perf_counter() - t0
        res = model.simulate(sim_time)
        print(f"  monolithic Radau  wall {res.wall_time:8.2f} s   real-time factor "
              f"{res.wall_time / sim_time:7.2f}   ({res.n_steps} steps, {res.n_rhs} RHS evaluations; "
              f"reading the archive {t_read:.2f} s)")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=["step_force", "step_rate"])
    parser.add_argument("--archives", type=Path, default=REPO / "build" / "ssp")
    parser.add_argument("--stop-time", type=float, default=None, help="default: each archive's stop time")
    parser.add_argument("--no-libcosim", action="store_true")
    parser.add_argument("--no-monolithic", action="store_true")
    args = parser.parse_args(argv)
    print("targets: real-time factor <= 1, master's own share < 10 %")
    for name in args.scenarios:
        bench(name, args.archives, args.stop_time, not args.no_libcosim, not args.no_monolithic)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
