"""The `harness` command: a thin argparse layer over library functions.

Errors a user can cause (bad archives, bad options, failing FMUs) are printed as one line
`harness: error: <file>: <element>: <message>` (control characters escaped, length bounded) with a
non-zero exit code, never a traceback: 1 bad input or option (argparse's usage errors included),
2 a component failed mid-run, 128 + N a signal N stopped the run (130 SIGINT, 143 SIGTERM, 129
SIGHUP). `harness validate` exits with the number of problems (capped at 125).
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from harness.errors import say as _say

#: True while the collector is off for the start-up (see `entry`), until `_end_start_up`
_GC_PAUSED = False


def _cmd_build(args: argparse.Namespace) -> int:
    from buildtools.build import build_all

    for path in build_all(only=set(args.only) if args.only else None):
        print(f"built {path}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from buildtools.demo import run_platform_demo

    return run_platform_demo()


def _run_options(args: argparse.Namespace):
    from harness.run import RunOptions

    return RunOptions(
        stop_time=args.stop_time,
        step=args.step,
        algorithm=args.algorithm,
        coupling=args.coupling,
        feedthrough=args.feedthrough,
        output=args.output,
        interval=args.interval,
        variables=_split(args.variables),
        sets=args.set or (),
        plot=args.plot,
        progress=not args.quiet,
        tolerance=args.tolerance,
        min_step=args.min_step,
        max_step=args.max_step,
        error_estimate=args.error_estimate,
        step_controller=args.step_controller,
        iterations=args.iterations,
    )


def _split(values: Sequence[str] | None) -> list[str] | None:
    if not values:
        return None
    return [v for item in values for v in item.split(",") if v]


def _cmd_run(args: argparse.Namespace) -> int:
    from harness.errors import HarnessError
    from harness.run import run_scenario

    if args.step_log is not None and args.tolerance is None:
        raise HarnessError("needs --tolerance (error-controlled steps)", "--step-log")
    result = run_scenario(args.archive, _run_options(args), on_initialized=_end_start_up)
    if args.step_log is not None and result.adaptive is not None:
        result.adaptive.write_steps(args.step_log)
    _print_summary(result)
    return 0


def _print_summary(result) -> None:
    print(f"wrote {result.output} ({result.rows} rows, {len(result.columns) - 1} variables)")
    print(
        f"simulated {result.start_time:g} .. {result.end_time:g} s in {result.steps_done} steps of "
        f"{result.step:g} s ({result.algorithm}, {result.coupling} coupling, feed-through "
        f"{'resolved' if result.feedthrough == 'resolve' else 'read after doStep'}; "
        f"order {', '.join(result.order)})"
    )
    if result.adaptive is not None:
        print(f"adaptive steps: {result.adaptive.summary()}")
    rtf = result.real_time_factor
    print(f"wall time {result.wall_time:.3f} s, real-time factor {rtf:.3g} (wall / simulated time)")
    if result.metrics is not None:
        print(result.metrics.summary())
    if result.plot is not None:
        print(f"plot {result.plot}")


def _cmd_compare(args: argparse.Namespace) -> int:
    from studies.compare import compare, format_table

    results = compare(
        args.archives, args.out_dir, step=args.step, algorithm=args.algorithm, interval=args.interval,
        sets=args.set or (), progress=not args.quiet, stop_time=args.stop_time,
    )
    print(format_table(results), end="")
    print(f"wrote {args.out_dir / 'comparison.csv'} and {args.out_dir / 'comparison.png'}")
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    from harness.run import describe_archive

    print(describe_archive(args.archive))
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from harness.run import RunOptions, validate_archive

    warnings: list = []
    problems = validate_archive(args.archive, RunOptions(algorithm=args.algorithm), warnings)
    for w in warnings:
        print(f"warning: {w}")
    for p in problems:
        print(p)
    print(f"{args.archive}: {'valid' if not problems else f'{len(problems)} problem(s)'}")
    return min(len(problems), 125)


def _positive_float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None


def _cmd_env(args: argparse.Namespace) -> int:
    from buildtools.host_env import format_shell, host_environment

    sys.stdout.write(format_shell(host_environment()))
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors and exit code 1 (2 is reserved for mid-run failures)."""

    def error(self, message: str) -> NoReturn:
        from harness.errors import one_line

        raise _UsageError(one_line(f"{self.prog}: {message} (see {self.prog} --help)"))


class _UsageError(Exception):
    pass


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The CLI's parser. `command`: the subcommand the arguments name, if known; `sweep` (and its
    imports, which cost start-up time) is added unless it is one of the others."""
    from harness.master.algorithms import DEFAULT_FEEDTHROUGH, FEEDTHROUGH_MODES
    from harness.master.couplings import COUPLINGS, DEFAULT_COUPLING
    from harness.master.error_estimate import DEFAULT_ESTIMATE, ESTIMATES

    parser = _Parser(prog="harness", description="Stewart platform co-simulation harness")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("build", help="build every FMU (and scenario archive) into build/")
    p.add_argument("--only", nargs="*", help="model names to build")
    p.set_defaults(func=_cmd_build)
    p = sub.add_parser("demo", help="simulate the PlatformDynamics FMU alone under fmpy")
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("run", help="run an SSP archive (.ssp or folder) and record a CSV")
    p.add_argument("archive", type=Path)
    p.add_argument("--stop-time", type=_positive_float, help="stop time in s (default: the archive's)")
    p.add_argument("--step", type=_positive_float, help="communication step in s (default: the archive's)")
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default="gauss-seidel")
    p.add_argument("--coupling", choices=COUPLINGS, default=DEFAULT_COUPLING,
                   help="input coupling over a step: zoh holds the published values, midpoint/quadratic "
                   "set their step average extrapolated from the last ones (-limited: not across jumps); "
                   "default auto: midpoint for both algorithms")
    p.add_argument("--feedthrough", choices=FEEDTHROUGH_MODES, default=DEFAULT_FEEDTHROUGH,
                   help="resolve (default): outputs that depend directly on inputs (controllers, contact) "
                   "are re-read at every communication point on that point's inputs; off: read after doStep "
                   "only (libcosim, Ecos), so under jacobi they lag their inputs by a step")
    p.add_argument("--output", type=Path, help="output file, format by extension: .csv or .parquet "
                   "(pip extra [parquet]); default: <archive>.csv next to the archive")
    p.add_argument("--interval", type=_positive_float, help="output interval in s (a multiple of the step)")
    p.add_argument(
        "--variables",
        action="append",
        metavar="COMP.VAR[,...]",
        help="variables to record (fnmatch patterns allowed; default: all outputs)",
    )
    p.add_argument("--set", action="append", metavar="COMP.PARAM=VALUE", help="override a parameter")
    p.add_argument("--plot", type=Path, metavar="FILE.png", help="also plot the recorded columns")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--tolerance", type=_positive_float,
                   help="error-controlled steps: the tolerance of each step's local error estimate "
                   "(relative, and times each signal's nominal size absolute; harness/README.md); "
                   "the first step is --step")
    p.add_argument("--min-step", type=_positive_float, help="with --tolerance: the smallest step "
                   "(default: the first step / 64)")
    p.add_argument("--max-step", type=_positive_float, help="with --tolerance: the largest step "
                   "(default: 10 x the first step)")
    p.add_argument("--error-estimate", choices=ESTIMATES, default=DEFAULT_ESTIMATE,
                   help="with --tolerance: defect (the coupling's extrapolation against the published "
                   "output, no extra step; default) or doubling (one step against two half steps)")
    p.add_argument("--step-log", type=Path, metavar="FILE.csv", help="with --tolerance: one row per accepted "
                   "step (a doubled pair: one row): time, step, normalised error, rejections before it")
    p.add_argument("--iterations", type=int, default=0, metavar="N", help="with --tolerance: iterate each "
                   "macro step up to N times until the coupled signals converge (implicit-like coupling)")
    p.add_argument("--step-controller", choices=("pi", "i"), default="pi",
                   help="with --tolerance: pi (default: damps the accept-grow-reject cycle) or i "
                   "(elementary)")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("compare", help="run scenarios on the same move; figure and table of the metrics")
    p.add_argument("archives", type=Path, nargs="+", help="scenario archives (.ssp or folders)")
    p.add_argument("--out-dir", type=Path, default=Path("build/results"), help="default: build/results")
    p.add_argument("--step", type=_positive_float, help="communication step in s (default: each archive's)")
    p.add_argument("--stop-time", type=_positive_float,
                   help="the same stop time for every scenario, and one time axis in the figure")
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default="gauss-seidel")
    p.add_argument("--interval", type=_positive_float, help="output interval in s (a multiple of the step)")
    p.add_argument("--set", action="append", metavar="COMP.PARAM=VALUE", help="override in every scenario")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser("env", help='environment a non-Python FMI host needs (eval "$(harness env)")')
    p.set_defaults(func=_cmd_env)
    p = sub.add_parser("info", help="components, parameters and connections of an archive")
    p.add_argument("archive", type=Path)
    p.set_defaults(func=_cmd_info)

    p = sub.add_parser("validate", help="every check of run, without running; exit code = problems")
    p.add_argument("archive", type=Path)
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default="gauss-seidel")
    p.set_defaults(func=_cmd_validate)
    from harness.deploy import add_deploy_parsers

    add_deploy_parsers(sub)
    if command is None or command not in sub.choices:  # `sweep`, or a misspelt command: its choices
        from harness.sweep.cli import add_sweep_parser

        add_sweep_parser(sub)
    return parser


def _command_of(argv: Sequence[str] | None) -> str | None:
    """The subcommand `argv` names (its first word, when no option precedes it), else None: then
    the whole parser is built (help, usage errors)."""
    words = sys.argv[1:] if argv is None else list(argv)
    return words[0] if words and not words[0].startswith("-") else None


def _partial_note(err: BaseException) -> str:
    result = getattr(err, "result", None)
    if result is None:
        return ""
    if not result.rows:
        return "; no rows written"
    return f"; {result.rows} rows up to t={result.end_time:g} s kept in {result.output}"


def main(argv: Sequence[str] | None = None) -> int:
    from harness.errors import HarnessError, StepFailedError
    from harness.signals import RunInterruptedError, deferred_signals

    try:
        with deferred_signals():
            try:
                args = build_parser(_command_of(argv)).parse_args(argv)
            except _UsageError as err:
                _say(f"harness: error: {err}")
                return 1
            if args.func is not _cmd_run:  # `run` ends the start-up when its components are initialised
                _end_start_up()
            return int(args.func(args) or 0)
    except RunInterruptedError as err:
        _say(f"harness: interrupted ({err.signal_name}){_partial_note(err)}")
        return err.exit_code
    except KeyboardInterrupt:  # a SIGINT outside the handlers' reach (e.g. during start-up)
        _say("harness: interrupted (SIGINT)")
        return 130
    except StepFailedError as err:
        _say(f"harness: error: {err}{_partial_note(err)}")
        return 2
    except HarnessError as err:
        _say(f"harness: error: {err}")
        return 1
    except OSError as err:  # the output streams or files: full disk, closed stdout, ...
        where = f"{err.filename}" if err.filename else "cannot write to standard output"
        _say(f"harness: error: {where}: {err.strerror or err}")
        return 1
    except Exception as err:  # noqa: BLE001 - a bug must still end in one line, never a traceback
        _say(f"harness: error: internal error {type(err).__name__}: {err}")
        return 1


def _reopen_closed_standard_streams() -> None:
    """Give closed fds 0-2 /dev/null: otherwise the CSV file would be opened as fd 1 and anything
    printed (an FMU's C library, a log line) would land in the results."""
    for fd in (0, 1, 2):
        try:
            os.fstat(fd)
        except OSError:
            os.open(os.devnull, os.O_RDWR)
    if sys.stdout is None:  # Python found fd 1 closed at start-up
        sys.stdout = open(1, "w", closefd=False)  # noqa: SIM115 - lives as long as the process
    if sys.stderr is None:
        sys.stderr = open(2, "w", closefd=False)  # noqa: SIM115


#: OpenBLAS's worker threads for numpy's and scipy's BLAS, unless the user's environment sets them
BLAS_THREADS_ENV = "OPENBLAS_NUM_THREADS"


def _single_threaded_blas() -> None:
    """One OpenBLAS thread (set before numpy and scipy load their OpenBLAS), unless the environment
    says otherwise. Every BLAS/LAPACK call of a run is on tiny matrices (a 2x2 expm per servovalve,
    3- to 6-element products in the kernels), where a worker thread only costs: each expm waits
    for the workers, which then keep spinning on another core; one thread computes the same
    results (`python bench/startup.py` measures the start-up)."""
    os.environ.setdefault(BLAS_THREADS_ENV, "1")


def _pause_gc_for_start_up() -> None:
    """Switch the cyclic collector off for the start-up. It creates about a million objects that live
    to the end (modules, numba's types, each FMU's bundled modules) and few cycles to collect; the
    collector would traverse the young ones every few thousand allocations."""
    global _GC_PAUSED
    if gc.isenabled():
        gc.disable()
        _GC_PAUSED = True


def _end_start_up() -> None:
    """The start-up is over (a run's components are initialised, or another command's arguments are
    parsed): its objects move out of the collector's reach (`gc.freeze`) and the collector runs
    again, so that a long run's garbage cycles are collected; it collects the young generation
    every 20000 allocations instead of 700."""
    global _GC_PAUSED
    if _GC_PAUSED:
        _GC_PAUSED = False
        gc.freeze()
        gc.set_threshold(20_000, 50, 50)
        gc.enable()


def entry() -> None:
    """The console script: `main`, its code as the exit status (a normal interpreter exit: our FMU
    binaries run no code at exit, see fmus/export/README.md); a full or closed stdout is one line."""
    _reopen_closed_standard_streams()
    _single_threaded_blas()
    _pause_gc_for_start_up()
    code = main()
    try:
        sys.stdout.flush()
    except (OSError, ValueError, AttributeError) as err:  # stdout full or closed
        _say(f"harness: error: cannot write to standard output: {getattr(err, 'strerror', None) or err}")
        code = code or 1
        # the interpreter flushes stdout again at exit: let that go to /dev/null, not fail again
        with contextlib.suppress(OSError, ValueError, AttributeError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    with contextlib.suppress(OSError, ValueError, AttributeError):
        sys.stderr.flush()
    # the interpreter's shutdown runs full garbage collections over every live object (numba's
    # types, each FMU's modules), a noticeable part of a short run. Everything is written and closed
    # by now and the process ends, so move the survivors out of the collector's reach (destructors still run).
    gc.freeze()
    sys.exit(code)


if __name__ == "__main__":
    entry()
