"""Co-simulation speed per scenario and master algorithm, beside libcosim and Ecos on the same archive.

    .venv/bin/python bench/cosim.py [--scenarios step_force step_rate ...] [--archives build/ssp]
        [--algorithms gauss-seidel jacobi] [--stop-time 0.15] [--step H]
        [--harness-args "--coupling X ..."] [--no-libcosim] [--no-ecos] [--monolithic]
        [--json FILE] [--markdown] [--update-readme]

Per scenario (default: every archive in build/ssp) at the archive's step (or --step), run to
--stop-time (default 0.15 s, past the paper's move at 0.1 s; `--stop-time 0` = the archive's), for
each master algorithm:

* `harness run` as the user runs it (the CLI in a new process, every output recorded at its default
  interval into a CSV): the process's wall time over the simulated time is the real-time factor,
  cold (the first run of that scenario and algorithm here: imports, JIT, numba's cache) and warm (the
  faster of two more processes); the CLI's own "wall time" (initialise .. terminate) is kept too;
* in this process, `run_scenario` with the same options (the CLI's own parser builds them, so
  `--harness-args` reach both): 10 steps to warm the process, the fastest of three warm runs, the wall
  per step of the stepping alone (from the end of the initialisation to the run's return, over the
  steps; the fastest of the three), then an
  instrumented run (its proxies' measured cost per call removed): the share of
  the wall time inside each FMU type (summed over its instances), in the recorder, in other
  observers, and in the master (the rest); see bench/cosim_timing.py;
* libcosim and Ecos (bench/cosim_engines.py) on the same archive, step and stop time, once per
  scenario, in a new process each, with two ratios ours / theirs: the whole process (the warm
  `harness run` process against theirs, each timed from outside: the same work from start to
  answer) and the run (the warm `harness run`'s own wall time, initialise .. terminate, against their
  stepping wall after loading and instantiating; Ecos initialises before it); the in-process warm
  run's ratio is printed too. They record nothing, we record every output.

The machine's load average (os.getloadavg) is recorded at the start and the end of each scenario:
figures from a busy machine are not comparable. `--json FILE` writes everything measured;
`--markdown` prints the README table; `--update-readme` rewrites the README's section from this run
(bench/cosim_report.py does the same from a saved JSON).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import platform
import re
import shlex
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
for p in (REPO, REPO / "bench"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

from cosim_engines import EngineTime, run_ecos, run_libcosim  # noqa: E402
from cosim_report import markdown_table, ours_wall, update_readme  # noqa: E402
from cosim_timing import HookMissingError, Timers, proxy_cost  # noqa: E402

ALGORITHMS = ("gauss-seidel", "jacobi")
DEFAULT_STOP = 0.15


def _load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def harness_command() -> list[str]:
    script = Path(sys.executable).with_name("harness")
    if script.exists():
        return [str(script)]
    return [sys.executable, "-c", "from harness.cli import entry; entry()"]


def _run_args(archive: Path, algorithm: str, output: Path, stop: float | None, step: float | None,
              extra: Sequence[str]) -> list[str]:
    args = ["run", str(archive), "--algorithm", algorithm, "--output", str(output), "--quiet"]
    if stop is not None:
        args += ["--stop-time", repr(stop)]
    if step is not None:
        args += ["--step", repr(step)]
    return args + list(extra)


def run_cli(archive: Path, algorithm: str, stop: float | None, step: float | None,
            extra: Sequence[str]) -> dict:
    """One `harness run` in a new process: its wall time and the wall time it reports."""
    with tempfile.TemporaryDirectory(prefix="bench_cosim_") as tmp:
        cmd = harness_command() + _run_args(archive, algorithm, Path(tmp) / "out.csv", stop, step, extra)
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if proc.returncode != 0:
        return {"error": (proc.stderr or proc.stdout).strip().splitlines()[-1:][0][:300]
                if (proc.stderr or proc.stdout).strip() else f"exit {proc.returncode}"}
    out: dict = {"process_wall": wall, "loop_wall": None}
    found = re.search(r"wall time ([0-9.eE+-]+) s", proc.stdout)
    if found:
        out["loop_wall"] = float(found.group(1))
    found = re.search(r"simulated (\S+) \.\. \S+ s in \d+ steps of (\S+) s", proc.stdout)
    if found:
        out["start"], out["step"] = float(found.group(1)), float(found.group(2))
    return out


def run_options(archive: Path, algorithm: str, output: Path, stop: float | None, step: float | None,
                extra: Sequence[str]):
    """RunOptions exactly as `harness run` builds them from the same arguments."""
    from harness import cli

    args = cli.build_parser().parse_args(_run_args(archive, algorithm, output, stop, step, extra))
    build = getattr(cli, "_run_options", None)
    if build is None:
        if extra:
            raise SystemExit("bench: harness.cli._run_options is gone: --harness-args cannot be passed "
                             "in process; update bench/cosim.py")
        from harness.run import RunOptions

        return RunOptions(stop_time=stop, step=step, algorithm=algorithm, output=output, progress=False)
    return build(args)


def run_in_process(archive: Path, algorithm: str, stop: float | None, step: float | None,
                   extra: Sequence[str], timers: Timers | None = None):
    """`run_scenario` as the CLI calls it, `timers` installed if given; the result gets `stepping`,
    the wall time from the end of the initialisation to the return (s)."""
    from harness.run import run_scenario

    stamp: list[float] = []
    with tempfile.TemporaryDirectory(prefix="bench_cosim_") as tmp:
        options = run_options(archive, algorithm, Path(tmp) / "out.csv", stop, step, extra)
        with timers.installed() if timers is not None else contextlib.nullcontext():
            result = run_scenario(archive, options, on_initialized=lambda: stamp.append(time.perf_counter()))
        result.stepping = time.perf_counter() - stamp[0] if stamp else math.nan
        return result


def breakdown(archive: Path, algorithm: str, stop: float | None, step: float | None,
              extra: Sequence[str]) -> dict:
    """Shares of an instrumented in-process run's wall time, the proxies' own cost removed."""
    timers = Timers()
    try:
        result = run_in_process(archive, algorithm, stop, step, extra, timers)
    except HookMissingError as err:
        return {"error": f"no breakdown: {err}"}
    except Exception as err:  # the plain runs passed: the proxies no longer fit the master
        return {"error": f"no breakdown: the instrumented run failed ({type(err).__name__}: {err})"[:300]}
    inside, outside = proxy_cost()
    n_calls = sum(timers.calls.values())
    wall = result.wall_time - (inside + outside) * n_calls  # the run without the proxies
    buckets = {k: max(0.0, v - inside * timers.calls[k]) for k, v in timers.seconds.items()}
    timed = {k for k, n in timers.calls.items() if n}
    missing = sorted(set(timers.buckets_of.values()) - timed)
    out = {"wall": wall, "instrumented_wall": result.wall_time, "proxy_cost": [inside, outside],
           "master": wall - sum(buckets.values()),
           "buckets": {k: {"seconds": buckets[k], "calls": timers.calls[k]} for k in buckets}}
    if missing:
        out["warning"] = f"no call timed for {', '.join(missing)}: the master bypasses the slave objects"
    return out


def _fastest(runs) -> dict:
    """The run of the least process wall time (a failed one if all failed)."""
    runs = list(runs)
    ok = [r for r in runs if "process_wall" in r]
    return min(ok, key=lambda r: r["process_wall"]) if ok else runs[0]


def _engine(res: EngineTime | str) -> dict:
    if isinstance(res, str):
        return {"error": res}
    return {"setup": res.setup, "wall": res.wall, "process": res.process}


def bench_scenario(archive: Path, algorithms: Sequence[str], stop: float | None, step: float | None,
                   extra: Sequence[str], libcosim: bool, ecos: bool, monolithic: bool) -> dict:
    name = archive.stem
    entry: dict = {"scenario": name, "load_start": _load(), "algorithms": {}}
    for algorithm in algorithms:
        row: dict = {"cli_cold": run_cli(archive, algorithm, stop, step, extra),
                     "cli_warm": _fastest(run_cli(archive, algorithm, stop, step, extra) for _ in range(2))}
        cold = row["cli_cold"]  # warm this process (imports, JIT, caches) over a few steps:
        short = cold["start"] + 10 * cold["step"] if "step" in cold else stop
        run_in_process(archive, algorithm, short, step, extra)
        runs = [run_in_process(archive, algorithm, stop, step, extra) for _ in range(3)]
        warm = min(runs, key=lambda r: r.wall_time)
        entry.update(step=warm.step, start=warm.start_time, stop=warm.end_time, n_steps=warm.steps_done,
                     columns=len(warm.columns) - 1, rows=warm.rows)
        stepping = min(r.stepping for r in runs) / max(warm.steps_done, 1)
        row["in_process"] = {"wall": warm.wall_time, "per_step": stepping}
        row["breakdown"] = breakdown(archive, algorithm, stop, step, extra)
        entry["algorithms"][algorithm] = row
        print_row(entry, algorithm, row)
    sim_stop, sim_step = entry["stop"], entry["step"]
    if libcosim:
        entry["libcosim"] = _engine(run_libcosim(archive, sim_stop - entry["start"], sim_step))
    if ecos:
        entry["ecos"] = _engine(run_ecos(archive, sim_stop - entry["start"], sim_step))
    if monolithic:
        entry["monolithic"] = run_monolithic(archive, sim_stop - entry["start"])
    print_engines(entry)
    entry["load_end"] = _load()
    return entry


def run_monolithic(archive: Path, sim_time: float) -> dict:
    from studies.monolithic import MonolithicModel
    from studies.scenario_values import read_system

    try:
        res = MonolithicModel(read_system(archive)).simulate(sim_time)
    except Exception as err:  # reported, the bench goes on
        return {"error": f"{type(err).__name__}: {err}"[:300]}
    return {"wall": res.wall_time}


# ------------------------------------------------------------------------------------------ printing
def print_row(entry: dict, algorithm: str, row: dict) -> None:
    sim = entry["stop"] - entry["start"]
    print(f"\n{entry['scenario']} ({algorithm}): {entry['start']:g} .. {entry['stop']:g} s, step "
          f"{entry['step']:g} s, {entry['n_steps']} steps, {entry['columns']} outputs recorded "
          f"(load {entry['load_start'][0]:.1f})")
    for label in ("cli_cold", "cli_warm"):
        run = row[label]
        if "error" in run:
            print(f"  harness run {label[4:]:5s} failed: {run['error']}")
            continue
        loop = f", its own wall {run['loop_wall']:.2f} s" if run.get("loop_wall") is not None else ""
        print(f"  harness run {label[4:]:5s} process {run['process_wall']:7.2f} s   real-time factor "
              f"{run['process_wall'] / sim:6.2f}{loop}")
    wall = row["in_process"]["wall"]
    print(f"  in process, warm    {wall:7.2f} s   real-time factor {wall / sim:6.2f}   "
          f"{wall / entry['n_steps'] * 1e6:.0f} us per step")
    parts = row["breakdown"]
    if "error" in parts:
        print(f"  {parts['error']}")
        return
    inside, outside = parts["proxy_cost"]
    print(f"  instrumented        {parts['instrumented_wall']:7.2f} s   ({parts['wall']:.2f} s without the "
          f"proxies' {inside * 1e9:.0f} + {outside * 1e9:.0f} ns a call)")
    for key, b in sorted(parts["buckets"].items(), key=lambda kv: -kv[1]["seconds"]):
        n = b["calls"]
        print(f"    {key:22s} {100 * b['seconds'] / parts['wall']:5.1f} %  {b['seconds']:7.3f} s  "
              f"{n:8d} calls  {b['seconds'] / max(n, 1) * 1e6:6.1f} us a call")
    print(f"    {'master (the rest)':22s} {100 * parts['master'] / parts['wall']:5.1f} %  "
          f"{parts['master']:7.3f} s")
    if "warning" in parts:
        print(f"  warning: {parts['warning']}")


def print_engines(entry: dict) -> None:
    for key, label in (("libcosim", "libcosim"), ("ecos", "Ecos"), ("monolithic", "monolithic")):
        res = entry.get(key)
        if res is None:
            continue
        if "error" in res:
            print(f"  {label:10s} {res['error']}")
            continue
        ratios = ", ".join(f"{a} {ours_wall(row) / res['wall']:.2f} (in process "
                           f"{row['in_process']['wall'] / res['wall']:.2f})"
                           for a, row in entry["algorithms"].items())
        setup = f"set-up {res['setup']:.2f} s; " if "setup" in res else ""
        print(f"  {label:10s} wall {res['wall']:7.2f} s ({setup}ours / theirs: {ratios})")
        if "process" in res:
            whole = ", ".join(f"{a} {row['cli_warm']['process_wall'] / res['process']:.2f}"
                              for a, row in entry["algorithms"].items() if "process_wall" in row["cli_warm"])
            print(f"  {'':10s} whole process {res['process']:7.2f} s (ours / theirs: {whole})")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", help="default: every archive in --archives")
    parser.add_argument("--archives", type=Path, default=REPO / "build" / "ssp")
    parser.add_argument("--algorithms", nargs="+", default=list(ALGORITHMS), choices=ALGORITHMS)
    parser.add_argument("--stop-time", type=float, default=DEFAULT_STOP,
                        help=f"simulated stop time in s (default {DEFAULT_STOP}; 0 = each archive's)")
    parser.add_argument("--step", type=float, help="communication step in s (default: each archive's)")
    parser.add_argument("--harness-args", default="",
                        help="more `harness run` options, one string (e.g. \"--coupling X\"), passed to the "
                             "CLI runs and parsed by its parser for the in-process runs")
    parser.add_argument("--no-libcosim", action="store_true")
    parser.add_argument("--no-ecos", action="store_true")
    parser.add_argument("--monolithic", action="store_true", help="also time the monolithic reference")
    parser.add_argument("--json", type=Path, help="write every figure measured to this file")
    parser.add_argument("--markdown", action="store_true", help="print the README's speed table")
    parser.add_argument("--update-readme", action="store_true", help="rewrite README.md's speed table")
    args = parser.parse_args(argv)
    names = args.scenarios or sorted(p.stem for p in args.archives.glob("*.ssp"))
    archives = [args.archives / f"{n}.ssp" for n in names]
    absent = [str(a) for a in archives if not a.exists()]
    if absent or not archives:
        parser.error(f"no archive {', '.join(absent) or 'in ' + str(args.archives)} (run `make build`)")
    stop = args.stop_time if args.stop_time > 0 else None
    extra = shlex.split(args.harness_args)
    try:  # the CLI's own parser judges them, before anything runs
        run_options(archives[0], args.algorithms[0], Path("out.csv"), stop, args.step, extra)
    except (Exception, SystemExit) as err:  # argparse exits, harness.cli raises
        parser.error(f"--harness-args {args.harness_args!r}: {err}")
    data = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                        "platform": platform.platform(), "load_start": _load(),
                        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())},
            "settings": {"stop_time": stop, "step": args.step, "harness_args": extra,
                         "algorithms": list(args.algorithms)},
            "scenarios": []}
    print(f"load average {data['machine']['load_start']} on {os.cpu_count()} cores "
          "(figures from a busy machine are not comparable)")
    for archive in archives:
        data["scenarios"].append(bench_scenario(archive, args.algorithms, stop, args.step, extra,
                                                not args.no_libcosim, not args.no_ecos, args.monolithic))
    data["machine"]["load_end"] = _load()
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(data, indent=1) + "\n")
        print(f"\nwrote {args.json}")
    if args.markdown:
        print("\n" + markdown_table(data))
    if args.update_readme:
        changed = update_readme(REPO / "README.md", data, source=args.json)
        print("README.md speed table " + ("rewritten" if changed else "unchanged"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
