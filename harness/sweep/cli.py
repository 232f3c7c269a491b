"""The `harness sweep` subcommand: `add_sweep_parser(subparsers)` is called by harness/cli.py."""

from __future__ import annotations

import argparse
from pathlib import Path


def _cmd_sweep(args: argparse.Namespace) -> int:
    from harness.errors import HarnessError
    from harness.sweep import run_sweep

    *archives, spec = args.paths
    if not archives:
        raise HarnessError("give at least one archive and then the SPEC file", "harness sweep")
    out = args.out or Path("results") / Path(spec).stem
    result = run_sweep(
        archives, spec, out, workers=args.workers, scheduler=args.scheduler, save_traces=args.save_traces,
        metric=args.metric, sets=args.set or (), retry_failed=args.retry_failed, progress=not args.quiet,
        algorithm=args.algorithm, coupling=args.coupling, feedthrough=args.feedthrough,
        ship_archive=args.ship_archive,
    )
    print(result.summary)
    print(f"results {result.table}" + (f" and {result.parquet}" if result.parquet else ""))
    for path in result.heat_maps:
        print(f"heat map {path}")
    if result.n_run:
        print(f"ran {result.n_run} variants in {result.wall_time:.1f} s on {result.workers} worker(s): "
              f"{result.throughput_per_min:.1f} variants/min")
    return 0


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError("must be >= 0 (0: run serially in this process)")
    return n


def add_sweep_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add `harness sweep ARCHIVE [ARCHIVE ...] SPEC` to the harness subcommands."""
    p = subparsers.add_parser(
        "sweep", help="run many variants of a scenario on Dask (resumable); see docs/SWEEP.md",
        description="Run the variants of SPEC (a TOML file: grid, explicit variants or random samples) on "
                    "each ARCHIVE, one Dask task per variant; rerunning the same command skips the variants "
                    "already stored in --out.")
    p.add_argument("paths", nargs="+", metavar="ARCHIVE... SPEC",
                   help="one or more .ssp archives, then the SPEC")
    p.add_argument("--out", type=Path, help="output folder (default: results/<SPEC name>)")
    p.add_argument("--workers", type=_workers,
                   help="local worker processes (default: one per core; 0: serial, no Dask)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="use the Dask cluster at tcp://HOST:PORT instead")
    ship = p.add_mutually_exclusive_group()
    ship.add_argument("--ship-archive", action="store_true", default=None,
                      help="send the archive bytes to every worker once (default with --scheduler)")
    ship.add_argument("--shared-path", dest="ship_archive", action="store_false",
                      help="workers read the archive from its path (a shared file system; default locally)")
    p.add_argument("--metric", help="metric of the summary and the heat map (default: settling_time)")
    p.add_argument("--set", action="append", metavar="COMP.PARAM=VALUE",
                   help="override a parameter in every variant")
    p.add_argument("--save-traces", action="store_true", help="also write each variant's trajectory CSV")
    p.add_argument("--retry-failed", action="store_true", help="rerun the variants stored as failed")
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default="gauss-seidel")
    from harness.coupling import DEFAULT_COUPLING
    from harness.master import DEFAULT_FEEDTHROUGH, FEEDTHROUGH_MODES

    p.add_argument("--coupling", default=DEFAULT_COUPLING, help="input coupling, as harness run --coupling")
    p.add_argument("--feedthrough", choices=FEEDTHROUGH_MODES, default=DEFAULT_FEEDTHROUGH,
                   help="feed-through resolution, as harness run --feedthrough")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)
    return p
