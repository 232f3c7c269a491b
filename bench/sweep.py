"""Benchmark of `harness sweep`: serial vs a LocalCluster with 1 and with 2 workers.

The same variants (default 16) run three ways: serially in this process (`workers=0`, no Dask), on
a LocalCluster with one worker and with two workers (one single-threaded process each). Printed:
throughput (variants per minute) of each and the ratios; the Dask overhead per task,

    overhead = (workers * makespan - sum of the tasks' own time) / n_variants

relative to the mean variant run time (the target is < 5 %); and what the worker cache saves: the
one-time unpack/check of the archive (`harness.run.prepare`) against the per-task FMU instantiation.
The makespan runs from submitting the first task to storing the last row (cluster start-up is shown
separately; it is paid once per sweep).

    .venv/bin/python bench/sweep.py [--archive build/ssp/step_rate.ssp] [--variants 16]

Without --archive the toy archive of tests/sweep is built (2 FMUs, a setpoint and a servo whose
`substeps` sets the cost per step, tuned so one variant takes ~1 s like a short real run).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests" / "sweep"))


def _toy(tmp: Path, stop_time: float, substeps: int) -> tuple[Path, str]:
    from toy_archive import build_toy_archive

    archive = build_toy_archive(tmp, stop_time=stop_time, substeps=substeps)
    return archive, "platform.wn"


def _spec(tmp: Path, name: str, values: list[float], stop_time: float | None) -> Path:
    head = f"[sweep]\nstop_time = {stop_time!r}\n" if stop_time else ""
    text = head + f'[grid]\n"{name}" = [{", ".join(repr(v) for v in values)}]\n'
    path = tmp / "bench.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _instantiate_ms(archive: Path) -> tuple[float, float, int]:
    """(prepare s, instantiate+free ms per FMU, number of FMUs) on this process."""
    from harness.fmu import FmuSlave
    from harness.run import RunOptions, prepare

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        prep = prepare(archive, Path(tmp), RunOptions(progress=False))
        t_prep = time.perf_counter() - t0
        comps = list(prep.scenario.components.values())
        for c in comps:  # first instance imports the slave module: not counted
            FmuSlave(c.name, prep.loaded.unzipdirs[c.source], prep.loaded.models[c.source]).free()
        n = 5
        t0 = time.perf_counter()
        for _ in range(n):
            for c in comps:
                FmuSlave(c.name, prep.loaded.unzipdirs[c.source], prep.loaded.models[c.source]).free()
        per = (time.perf_counter() - t0) / (n * len(comps)) * 1e3
    return t_prep, per, len(comps)


def _run(archive: Path, spec: Path, out: Path, workers: int) -> dict:
    from harness.sweep import run_sweep
    from harness.sweep.store import read_results

    t0 = time.perf_counter()
    if workers == 0:
        res = run_sweep(archive, spec, out, workers=0, progress=False, log=lambda s: None)
        startup = 0.0
        makespan = res.run_time
    else:
        from harness.sweep import cluster

        # time the cluster start separately: open it here and hand its address to run_sweep
        with cluster.dask_client(None, workers) as client:
            startup = time.perf_counter() - t0
            address = client.scheduler.address
            res = run_sweep(archive, spec, out, scheduler=address, ship_archive=False, progress=False,
                            log=lambda s: None)
            makespan = res.run_time  # connect, submit, run, store every row
    rows = read_results(res.table)
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        raise SystemExit(f"bench variant failed: {bad[0]['error']}")
    task = [float(r["prepare_s"] or 0) + float(r["wall_time_s"]) for r in rows]
    run = [float(r["wall_time_s"]) for r in rows]
    prep = sum(float(r["prepare_s"] or 0) for r in rows)
    return {"workers": max(workers, 1), "n": len(rows), "makespan": makespan, "startup": startup,
            "task_sum": sum(task), "run_mean": statistics.mean(run), "prepare_sum": prep,
            "throughput": 60.0 * len(rows) / makespan}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--archive", type=Path, help="scenario archive (default: the toy archive)")
    ap.add_argument("--parameter", help="Real parameter to vary (with --archive), e.g. platform.top_mass")
    ap.add_argument("--values", help="comma-separated centre values (with --archive); spread by +-1 %%")
    ap.add_argument("--variants", type=int, default=16)
    ap.add_argument("--stop-time", type=float, default=None, help="stop time of every variant")
    ap.add_argument("--substeps", type=int, default=5000, help="toy servo sub-steps per step (cost knob)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp_s:
        tmp = Path(tmp_s)
        if args.archive is None:
            stop = args.stop_time or 0.5
            archive, name = _toy(tmp, stop, args.substeps)
            values = [20.0 + 2.0 * i for i in range(args.variants)]
        else:
            if not args.parameter or not args.values:
                raise SystemExit("--archive needs --parameter and --values")
            archive, name, stop = args.archive, args.parameter, args.stop_time
            centres = [float(v) for v in args.values.split(",")]
            n_c = len(centres)
            values = [centres[i % n_c] * (1 + 0.01 * (i // n_c)) for i in range(args.variants)]
        spec = _spec(tmp, name, values, stop)
        t_prep, t_inst, n_fmu = _instantiate_ms(archive)
        print(f"archive {archive.name}: {n_fmu} FMUs; unpack+check (harness.run.prepare) "
              f"{t_prep * 1e3:.0f} ms once per worker; instantiate+free {t_inst:.2f} ms per FMU per task")
        results = []
        for workers in (0, 1, 2):
            r = _run(archive, spec, tmp / f"out{workers}", workers)
            results.append(r)
            label = "serial (1 process)" if workers == 0 else f"LocalCluster, {workers} worker(s)"
            overhead = (r["workers"] * r["makespan"] - r["task_sum"]) / r["n"]
            print(f"{label:<28} {r['n']} variants in {r['makespan']:6.2f} s -> "
                  f"{r['throughput']:6.1f} variants/min  (mean variant {r['run_mean']:.3f} s; "
                  f"overhead/task {overhead * 1e3:6.1f} ms = "
                  f"{100 * overhead / r['run_mean']:5.2f} % of a variant"
                  + (f"; cluster start {r['startup']:.1f} s" if workers else "") + ")")
        s, one, two = (r["throughput"] for r in results)
        print(f"ratios: 1 worker / serial {one / s:.3f}, 2 workers / 1 worker {two / one:.3f} "
              f"(target >= 1.8), 2 workers / serial {two / s:.3f}")
        ov = [(r["workers"] * r["makespan"] - r["task_sum"]) / r["n"] / r["run_mean"] for r in results[1:]]
        print(f"Dask overhead per task: {100 * ov[0]:.2f} % (1 worker), {100 * ov[1]:.2f} % (2 workers) of a "
              "variant's run time (target < 5 %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
