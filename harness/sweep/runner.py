"""The per-variant task of `harness sweep` and its worker-side cache of prepared archives.

A task runs in a Dask worker process (or in the calling process for a serial run). The archive
reaches the worker as bytes (scattered once per worker by the client, so every worker of a
multi-machine cluster has it without a shared file system) and is unpacked and checked once per
worker process: `harness.run.prepare` extracts the .ssp and every FMU into a folder under the
worker's local directory and reads the model descriptions; the result is cached in the module-level
`_PREPARED`, keyed by the SHA-256 of the archive bytes. Each task then only instantiates the FMUs
from the unpacked folders (fmpy loads the binary, pythonfmu imports the slave class from the
already-imported module), applies the variant's parameters and runs. FMU instances are not
reused across tasks: instantiation costs ~1-3 ms per FMU once the folder exists (measured in
bench/sweep.py), while reusing instances would need fmi2Reset semantics pythonfmu does not give.

A task never raises for a variant's own failure: bad parameters, FMU errors and divergence come
back as a row with status "error" and the one-line message.
"""

from __future__ import annotations

import atexit
import hashlib
import math
import os
import shutil
import socket
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fmus.common.vocabulary import PLATFORM, SETPOINT
from harness.coupling import DEFAULT_COUPLING
from harness.errors import HarnessError
from harness.master import DEFAULT_FEEDTHROUGH
from harness.metrics import POSE_AXES as METRIC_AXES
from harness.metrics import is_pose_column, pose_step_metrics

#: Metric columns of a results row (harness.metrics definitions; times in s, overshoot a fraction).
METRIC_COLUMNS = (
    "axis", "t_step", "y0", "y_final", "rise_time", "settling_time", "overshoot", "steady_state_error",
    *(f"peak_dev_{a}" for a in METRIC_AXES),
    *(f"int_dev_{a}" for a in METRIC_AXES),
    "settling_time_5", "time_to_98",
)


@dataclass(frozen=True)
class ArchiveRef:
    """An archive as the tasks see it: its scenario name, the client's path and the SHA-256 of its bytes."""

    scenario: str
    path: str
    digest: str


@dataclass(frozen=True)
class VariantTask:
    """One variant: overrides (component, variable, coerced value), the experiment, trace wanted or not."""

    key: str
    overrides: tuple[tuple[str, str, Any], ...]
    stop_time: float
    step: float
    trace: bool = False
    algorithm: str = "gauss-seidel"
    coupling: str = DEFAULT_COUPLING  # harness.coupling.COUPLINGS
    feedthrough: str = DEFAULT_FEEDTHROUGH  # harness.master.FEEDTHROUGH_MODES


@dataclass
class _Cached:
    prepared: Any
    root: Path
    seconds: float
    uses: int = 0
    components: list[str] = field(default_factory=list)


_PREPARED: dict[str, _Cached] = {}
_ROOTS: list[Path] = []


def archive_bytes(path: Path) -> bytes:
    """The archive's bytes; a folder archive is zipped in memory (entries relative to the folder)."""
    if path.is_dir():
        import io
        import zipfile

        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
            for f in sorted(path.rglob("*")):
                if f.is_file():
                    zf.write(f, f.relative_to(path).as_posix())
        return buf.getvalue()
    try:
        return path.read_bytes()
    except OSError as err:
        raise HarnessError(f"cannot read the archive: {err.strerror}", str(path)) from None


def digest_of(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _cache_root() -> Path:
    try:
        from distributed import get_worker

        base = Path(get_worker().local_directory)
    except (ImportError, ValueError):
        base = Path(tempfile.gettempdir())
    root = Path(tempfile.mkdtemp(prefix="harness_sweep_", dir=base))
    _ROOTS.append(root)
    return root


@atexit.register
def _cleanup() -> None:  # pragma: no cover - process exit
    for root in _ROOTS:
        shutil.rmtree(root, ignore_errors=True)


def prepared_for(ref: ArchiveRef, data: bytes | None) -> tuple[_Cached, bool]:
    """The cached prepared archive of this process (unpacked on first use); (entry, was it a hit)."""
    hit = _PREPARED.get(ref.digest)
    if hit is not None:
        hit.uses += 1
        return hit, True
    from harness.run import RunOptions, prepare

    t0 = time.perf_counter()
    if data is None:
        data = Path(ref.path).read_bytes()
        if digest_of(data) != ref.digest:
            raise HarnessError("the archive changed on disk since the sweep started", ref.path)
    root = _cache_root()
    archive = root / f"{ref.scenario}.ssp"
    archive.write_bytes(data)
    prep = prepare(archive, root / "work", RunOptions(progress=False))
    entry = _Cached(prep, root, time.perf_counter() - t0, 1, list(prep.scenario.components))
    _PREPARED[ref.digest] = entry
    return entry, False


def clear_cache() -> None:
    """Forget (and delete) every prepared archive of this process."""
    for entry in _PREPARED.values():
        shutil.rmtree(entry.root, ignore_errors=True)
    _PREPARED.clear()


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


class _ArrayRecorder:
    """Observer: samples watched variables into a preallocated array (one row per communication point)."""

    def __init__(self, variables: list[tuple[str, str]], n_steps: int) -> None:
        self.variables = variables
        self.data = np.full((n_steps + 1, len(variables) + 1), np.nan)
        self.rows = 0

    @property
    def columns(self) -> list[str]:
        return ["time", *(f"{c}.{v}" for c, v in self.variables)]

    def attach(self, execution: Any) -> None:
        self._ex = execution
        self._probes = False
        for comp, var in self.variables:
            execution.watch(comp, var)
            if execution.by_name[comp].variables[var].causality != "output":
                self._probes = True
        self._plan: list[tuple[np.ndarray, int]] | None = None

    def sample(self, k: int, t: float) -> None:
        if self._plan is None:
            self._plan = [self._ex.watched_arrays(c, v) for c, v in self.variables]
        if self._probes:
            self._ex.refresh_probes()
        row = self.data[k]
        row[0] = t
        for j, (arr, idx) in enumerate(self._plan, start=1):
            row[j] = arr[idx]
        self.rows = k + 1

    def finish(self) -> None:
        pass

    def csv_bytes(self) -> bytes:
        lines = [",".join(self.columns)]
        lines += [",".join(repr(x) for x in row) for row in self.data[: self.rows].tolist()]
        return ("\n".join(lines) + "\n").encode("utf-8")


def _metrics_row(rec: _ArrayRecorder) -> dict[str, Any]:
    if rec.rows < 2:
        return {}
    cols = {name: rec.data[: rec.rows, j] for j, name in enumerate(rec.columns) if is_pose_column(name)}
    try:
        m = pose_step_metrics(cols)
    except ValueError:
        return {}
    return {} if m is None else m.as_row()


def execute(prep: Any, task: VariantTask) -> tuple[dict[str, Any], bytes | None]:
    """Run one variant on a prepared archive: (metrics and run figures, trace CSV bytes or None).

    The instantiate / set / initialize / run / terminate sequence of `harness.run.run_scenario`
    with the variant's overrides appended to the bound parameters; raises HarnessError on failure
    (StepFailedError carries `.row` with the partial figures).
    """
    from harness.master import n_steps_for
    from harness.run import Simulation, simulate_prepared

    wanted = prep.variables if task.trace else [
        (c, v) for c, v in prep.variables if c in (PLATFORM, SETPOINT)]
    rec = _ArrayRecorder(list(wanted), n_steps_for(prep.start, task.stop_time, task.step))
    simulation = Simulation(task.step, task.stop_time, task.algorithm, task.coupling, task.feedthrough,
                            overrides=task.overrides)
    outcome = simulate_prepared(prep, simulation, [rec])
    ex, error = outcome.execution, outcome.error
    row: dict[str, Any] = {"steps_done": ex.k, "end_time": ex.time(ex.k)}
    if error is None:
        last = rec.data[rec.rows - 1, 1:] if rec.rows else np.array([])
        if not np.all(np.isfinite(last)):
            error = HarnessError(f"t={row['end_time']:.9g} s: non-finite outputs at the end (diverged)")
        else:
            row.update(_metrics_row(rec))
    trace = rec.csv_bytes() if task.trace and rec.rows else None
    if error is not None:
        error.row = row  # type: ignore[attr-defined]
        error.trace = trace  # type: ignore[attr-defined]
        raise error
    return row, trace


def one_line(err: BaseException) -> str:
    text = str(err) if isinstance(err, HarnessError) else f"{type(err).__name__}: {err}"
    return " ".join(text.split()) or type(err).__name__


def run_task(ref: ArchiveRef, data: bytes | None, task: VariantTask) -> dict[str, Any]:
    """The Dask task: run one variant and return its results row (never raises for the variant's faults)."""
    from harness.fmu import FmuSlave
    from harness.signals import RunInterruptedError

    t0 = time.perf_counter()
    out: dict[str, Any] = {"key": task.key, "worker": _worker_name(), "status": "ok", "error": "",
                           "prepare_s": 0.0, "fatal": False, "trace": None}
    fatal_before = FmuSlave.fatal_seen
    try:
        entry, hit = prepared_for(ref, data)
        if not hit:
            out["prepare_s"] = entry.seconds
        if entry.prepared.problems:
            raise HarnessError.from_problem(entry.prepared.problems[0]) if len(entry.prepared.problems) == 1 \
                else _problems(entry.prepared.problems)
        t1 = time.perf_counter()
        row, trace = execute(entry.prepared, task)
        out.update(row)
        out["trace"] = trace
    except RunInterruptedError:  # a signal stops the sweep, it is not the variant's fault
        raise
    except Exception as err:  # every fault of the variant becomes its row
        t1 = locals().get("t1", t0)
        out["status"] = "error"
        out["error"] = one_line(err)
        out.update(getattr(err, "row", {}) or {})
        out["trace"] = getattr(err, "trace", None)
    t2 = time.perf_counter()
    out["wall_time_s"] = t2 - t1
    out["task_s"] = t2 - t0
    out["fatal"] = FmuSlave.fatal_seen and not fatal_before
    return out


def _problems(problems: list) -> HarnessError:
    from harness.errors import ProblemsError

    return ProblemsError(problems)


def is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
