"""`harness sweep`: many variants of a scenario as Dask tasks, one results row each, resumable.

    from harness.sweep import run_sweep
    result = run_sweep("build/ssp/step_rate.ssp", "ssp/studies/poses_payloads.toml", "results/study")

Order of work: parse the SPEC, read every archive and check every parameter name and value type
against the FMUs' model descriptions (one-line HarnessError, nothing runs), open the results
table and drop the variants already stored, connect to Dask (embedded LocalCluster or
`scheduler`), submit one task per remaining variant, append each row as its task ends, then write
Parquet (if pyarrow is importable), the summary and the heat maps. See docs/SWEEP.md.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.coupling import DEFAULT_COUPLING
from harness.errors import HarnessError
from harness.folder_lock import folder_lock
from harness.master import DEFAULT_FEEDTHROUGH
from harness.signals import RunInterruptedError
from harness.sweep.plan import ArchiveInfo, PlannedVariant, inspect_archive, plan_variants
from harness.sweep.runner import METRIC_COLUMNS, run_task
from harness.sweep.spec import EXPERIMENT_KEYS, MASTER_OPTIONS, SweepSpec, load_spec
from harness.sweep.store import RESULTS_CSV, ResultStore, read_results, stored_columns, write_parquet

__all__ = ["SweepResult", "run_sweep", "load_spec"]

RUN_COLUMNS = ("wall_time_s", "steps_done", "end_time", "prepare_s", "fatal", "worker")
NUMERIC_METRICS = tuple(c for c in METRIC_COLUMNS if c != "axis") + ("wall_time_s",)
DEFAULT_METRIC = "settling_time"


@dataclass
class SweepResult:
    """What a sweep did: counts, the files written, the summary text."""

    out_dir: Path
    table: Path
    parquet: Path | None
    n_variants: int
    n_skipped: int
    n_run: int
    n_ok: int
    n_failed: int
    wall_time: float
    workers: int
    run_time: float
    summary: str
    heat_maps: list[Path] = field(default_factory=list)
    rows: list[dict[str, str]] = field(default_factory=list)

    @property
    def throughput_per_min(self) -> float:
        """Variants run per minute of the execution phase (cluster start included, checks excluded)."""
        return 60.0 * self.n_run / self.run_time if self.run_time > 0 else float("nan")


def _columns(spec: SweepSpec, planned: Sequence[PlannedVariant]) -> list[str]:
    labels = list(dict.fromkeys(k for p in planned for k in p.labels))
    params = [n for n in spec.parameter_names() if n not in EXPERIMENT_KEYS]
    params += [n for p in planned for n in p.values if n not in params]
    labels = [c for c in labels if c not in params]
    return ["key", "scenario", *labels, *params, "stop_time", "step", *MASTER_OPTIONS, "status", "error",
            *METRIC_COLUMNS, *RUN_COLUMNS]


def _result_row(planned: PlannedVariant, out: dict[str, Any]) -> dict[str, Any]:
    row = planned.row()
    for c in ("status", "error", *METRIC_COLUMNS, *RUN_COLUMNS):
        if c in out:
            row[c] = out[c]
    return row


def _heat_map_dims(spec: SweepSpec) -> tuple[list[str], dict[str, list[str]]]:
    """Columns of the swept dimensions and, for grid axes, the order of their labels."""
    dims = spec.swept()
    order = {a.name: list(a.labels) for a in spec.axes}
    return dims, order


def run_sweep(
    archive: Path | str | Sequence[Path | str],
    spec_path: Path | str,
    out_dir: Path | str,
    workers: int | None = None,
    scheduler: str | None = None,
    save_traces: bool = False,
    metric: str | None = None,
    sets: Sequence[str] = (),
    retry_failed: bool = False,
    progress: bool = True,
    algorithm: str = "gauss-seidel",
    coupling: str = DEFAULT_COUPLING,
    feedthrough: str = DEFAULT_FEEDTHROUGH,
    ship_archive: bool | None = None,
    restart_after_fatal: bool = True,
    connect_timeout: float = 10.0,
    log: Any = None,
) -> SweepResult:
    """Run every variant of the SPEC on each archive; see the module docstring.

    `workers=0` runs the variants serially in this process (no Dask). `ship_archive` sends the
    archive bytes to the workers (once per worker) instead of letting them read the client's path;
    default: ship when `scheduler` is given. After a variant whose FMU returned fmi2Fatal, its
    worker is restarted (FMI forbids further calls into that process's FMUs) when the workers read
    the archive from the path (`restart_after_fatal`).
    """
    log = log or (lambda text: print(text, file=sys.stderr))
    spec = load_spec(spec_path)
    metric = metric or spec.metric or DEFAULT_METRIC
    if metric not in NUMERIC_METRICS:
        raise HarnessError(f"unknown metric {metric!r} (one of {', '.join(NUMERIC_METRICS)})", "--metric")
    from harness.master import ALGORITHMS

    if algorithm not in ALGORITHMS:
        raise HarnessError(f"unknown algorithm {algorithm!r}", "--algorithm")
    from harness.coupling import COUPLINGS
    from harness.master import FEEDTHROUGH_MODES

    if coupling not in COUPLINGS:
        raise HarnessError(f"unknown coupling {coupling!r}", "--coupling")
    if feedthrough not in FEEDTHROUGH_MODES:
        raise HarnessError(f"unknown feedthrough mode {feedthrough!r}", "--feedthrough")
    archives = [Path(archive)] if isinstance(archive, str | Path) else [Path(a) for a in archive]
    if not archives:
        raise HarnessError("no archive given")
    infos: list[ArchiveInfo] = []
    planned: list[PlannedVariant] = []
    base_stop = spec.base.get("stop_time")
    base_step = spec.base.get("step")
    for path in archives:
        info = inspect_archive(path, base_stop if isinstance(base_stop, float | int) else None,
                               base_step if isinstance(base_step, float | int) else None)
        if any(i.ref.scenario == info.ref.scenario for i in infos):
            raise HarnessError(f"two archives named {info.ref.scenario}", str(path))
        infos.append(info)
        planned += plan_variants(spec, info, list(sets), save_traces, algorithm, coupling, feedthrough)
    if not planned:
        raise HarnessError("the SPEC makes no variant", str(spec_path))
    if scheduler is not None:
        from harness.sweep.cluster import probe_scheduler

        probe_scheduler(scheduler, connect_timeout)
    elif workers is not None and workers < 0:
        raise HarnessError(f"--workers must be >= 0, got {workers}", "--workers")
    out_dir = Path(out_dir)
    columns = _columns(spec, planned)
    if len(infos) > 1 and "scenario" not in columns:  # pragma: no cover - always present
        columns.insert(1, "scenario")
    master = {"algorithm": algorithm, "coupling": coupling, "feedthrough": feedthrough}
    with folder_lock(out_dir, "harness sweep", log=log) as lock:
        t0 = time.perf_counter()
        _check_store_format(out_dir / RESULTS_CSV)
        store = ResultStore(out_dir, columns, lock)
        _write_manifest(out_dir, spec, infos, master, log)
        done = store.done(retry_failed)
        pending = [p for p in planned if p.key not in done]
        n_skipped = len(planned) - len(pending)
        if n_skipped:
            log(f"resuming: {n_skipped} of {len(planned)} variants already stored in {store.path}, "
                f"{len(pending)} to run")
        by_scenario = {i.ref.scenario: i for i in infos}
        n_workers = 0
        t_run = time.perf_counter()
        try:
            if pending:
                if workers == 0 and scheduler is None:
                    n_workers = 1
                    _run_serial(pending, by_scenario, store, out_dir, save_traces, progress, len(planned),
                                n_skipped)
                else:
                    n_workers = _run_dask(pending, by_scenario, store, out_dir, save_traces, progress,
                                          len(planned), n_skipped, workers, scheduler,
                                          scheduler is not None if ship_archive is None else ship_archive,
                                          restart_after_fatal, connect_timeout, log)
        except (KeyboardInterrupt, RunInterruptedError):
            store.close()
            stored = len(store.done())
            log(f"interrupted: {stored} of {len(planned)} variants stored in {store.path}; "
                "rerun the same command to run the rest")
            raise
        finally:
            store.close()
        run_time = time.perf_counter() - t_run
        wall = time.perf_counter() - t0
        keys = {p.key for p in planned}
        rows = [r for r in read_results(store.path) if r["key"] in keys]
        parquet = write_parquet(store.path, NUMERIC_METRICS)
        dims, order = _heat_map_dims(spec)
        label_cols = [c for c in columns[2:columns.index("stop_time")]]
        if len(infos) > 1:
            label_cols = ["scenario", *label_cols]
        text = summary_text(rows, metric, label_cols, len(planned), n_skipped)
        maps = _heat_maps(spec, rows, dims, order, metric, out_dir, [i.ref.scenario for i in infos])
        (out_dir / "summary.txt").write_text(text + "\n", encoding="utf-8")
        ran = [r for r in rows if r["key"] in {p.key for p in pending}]
        return SweepResult(out_dir, store.path, parquet, len(planned), n_skipped, len(ran),
                           sum(r["status"] == "ok" for r in rows), sum(r["status"] != "ok" for r in rows),
                           wall, n_workers, run_time, text, maps, rows)


def summary_text(rows: list[dict[str, str]], metric: str, label_cols: list[str], n: int, skipped: int) -> str:
    from harness.sweep.report import summary

    head = f"sweep of {n} variants ({skipped} taken from earlier runs)"
    return head + "\n" + summary(rows, metric, label_cols)


def _heat_maps(spec: SweepSpec, rows: list[dict[str, str]], dims: list[str], order: dict[str, list[str]],
               metric: str, out_dir: Path, scenarios: list[str]) -> list[Path]:
    from harness.sweep.report import heat_map, scatter_map

    if len(dims) != 2:
        return []
    x, y = dims
    maps = []
    for sc in scenarios:
        sel = [r for r in rows if r.get("scenario") == sc]
        if not sel:
            continue
        path = out_dir / f"heatmap_{metric}_{sc}.png"
        title = f"{sc}: {metric}"
        if spec.mode == "random":
            maps.append(scatter_map(sel, x, y, metric, path, title))
        else:
            maps.append(heat_map(sel, x, y, metric, path, order.get(x), order.get(y), title))
    return maps


def _check_store_format(path: Path) -> None:
    """Refuse to resume into rows whose keys do not name the master options (an older sweep's)."""
    header = stored_columns(path)
    if header is not None and not all(c in header for c in MASTER_OPTIONS):
        raise HarnessError("the stored rows come from an earlier harness sweep whose keys do not include "
                           "the master options (algorithm, coupling, feed-through), so they cannot be "
                           "resumed; the folder stays readable: choose another --out (or move "
                           "results.csv aside) to run this sweep", str(path))


def _write_manifest(out_dir: Path, spec: SweepSpec, infos: list[ArchiveInfo], master: dict[str, str],
                    log: Any) -> None:
    path = out_dir / "sweep.json"
    archives = {i.ref.scenario: {"path": i.ref.path, "sha256": i.ref.digest} for i in infos}
    if path.exists():
        try:
            old = json.loads(path.read_text(encoding="utf-8")).get("archives", {})
        except (OSError, ValueError):
            old = {}
        for name, entry in archives.items():
            prev = old.get(name)
            if prev and prev.get("sha256") != entry["sha256"]:
                log(f"warning: archive {name} changed since earlier rows were stored in {out_dir} "
                    "(stored variants are still skipped; use another --out for a fresh sweep)")
    manifest = {"spec": str(spec.path), "name": spec.name, "mode": spec.mode, "archives": archives,
                "master": master}
    path.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")


def _finish_row(planned: PlannedVariant, out: dict[str, Any], store: ResultStore, out_dir: Path,
                save_traces: bool) -> dict[str, Any]:
    trace = out.pop("trace", None)
    if save_traces and trace:
        traces = out_dir / "traces"
        traces.mkdir(exist_ok=True)
        (traces / f"{planned.scenario}_{planned.key}.csv").write_bytes(trace)
    row = _result_row(planned, out)
    store.append(row)
    return row


def _bar(progress: bool, total: int, initial: int) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="variant", disable=not progress, dynamic_ncols=True,
                desc="sweep")


def _run_serial(pending: list[PlannedVariant], infos: dict[str, ArchiveInfo], store: ResultStore,
                out_dir: Path, save_traces: bool, progress: bool, total: int, skipped: int) -> None:
    with _bar(progress, total, skipped) as bar:
        for p in pending:
            info = infos[p.scenario]
            out = run_task(info.ref, info.data, p.task)
            _finish_row(p, out, store, out_dir, save_traces)
            bar.update(1)


def _run_dask(pending: list[PlannedVariant], infos: dict[str, ArchiveInfo], store: ResultStore, out_dir: Path,
              save_traces: bool, progress: bool, total: int, skipped: int, workers: int | None,
              scheduler: str | None, ship: bool, restart_after_fatal: bool, connect_timeout: float,
              log: Any) -> int:
    from distributed import as_completed

    from harness.sweep.cluster import dask_client

    with dask_client(scheduler, workers, connect_timeout) as client:
        n_workers = len(client.scheduler_info(n_workers=-1)["workers"]) if scheduler else (workers or 0)
        if scheduler and n_workers == 0:
            raise HarnessError(f"the Dask scheduler at {scheduler} has no workers", "--scheduler")
        data = {}
        for name, info in infos.items():
            data[name] = client.scatter(info.data, broadcast=True, hash=False) if ship else None
        futures = {}
        for p in pending:
            info = infos[p.scenario]
            fut = client.submit(run_task, info.ref, data[p.scenario], p.task, key=f"variant-{p.key}-{id(p)}",
                                pure=False, retries=0)
            futures[fut] = p
        restarts = 0
        try:
            with _bar(progress, total, skipped) as bar:
                for fut in as_completed(list(futures), loop=client.loop):
                    p = futures.pop(fut)
                    try:
                        out = fut.result()
                    except Exception as err:  # a worker died (KilledWorker) or the task could not start
                        from harness.sweep.runner import one_line

                        out = {"status": "error", "error": f"task failed: {one_line(err)}"}
                    _finish_row(p, out, store, out_dir, save_traces)
                    bar.update(1)
                    if out.get("fatal") and restart_after_fatal and not ship and out.get("worker"):
                        restarts += 1
                        try:
                            client.restart_workers([out["worker"]], raise_for_error=False)
                        except Exception as err:  # pragma: no cover - best effort
                            log(f"warning: could not restart worker {out['worker']}: {err}")
        except BaseException:
            client.cancel(list(futures), force=True)
            raise
        if restarts:
            log(f"restarted {restarts} worker(s) after fmi2Fatal")
        if not scheduler:
            from harness.sweep.cluster import default_workers

            n_workers = workers or default_workers()
    return n_workers
