"""The whole study: workspace, linear map (Dask tasks, resumable by chunk), co-simulated sample
(`harness sweep`, resumable by variant), cosim.csv, figures and study.json (sizes, wall times)."""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from buildtools.build import scenario_path
from harness.errors import HarnessError
from studies.workspace import reach as ws
from studies.workspace.cosim import SCENARIOS, merge, plan, write_spec
from studies.workspace.linear import COLUMNS, PAYLOADS, chunk_rows
from studies.workspace.tables import SLICE_HEIGHTS, columns_of, read_csv_rows

SEED = 16
CHUNK = 200  # poses per linear-map task (x 3 payloads x 2 schemes rows)
MIN_GRID = 200  # below this many poses the map is random poses only


@dataclass(frozen=True)
class Options:
    poses: int
    cosim: int
    out: Path
    workers: int | None = None
    scheduler: str | None = None
    stop_time: float | None = None
    volume_samples: int = 400_000
    chunk: int = CHUNK


def pose_set(n: int) -> tuple[np.ndarray, list[str]]:
    """n poses inside the workspace: slice grids (x-y at SLICE_HEIGHTS, tilt at the centre), then
    uniform random poses; deterministic for a given n. Returns poses (n, 6) and each one's set."""
    rng = np.random.default_rng(SEED)
    poses, sets = [], []
    if n >= MIN_GRID:
        side = int(min(25, max(5, math.sqrt(n / 8))))
        xy = np.linspace(-0.65, 0.65, side)
        X, Y = np.meshgrid(xy, xy, indexing="ij")
        for z in SLICE_HEIGHTS:
            g = np.zeros((side * side, 6))
            g[:, 0], g[:, 1], g[:, 2] = X.ravel(), Y.ravel(), z
            g = g[ws.inside(g)]
            poses.append(g)
            sets += [f"xy_z{z:.2f}"] * len(g)
        ab = np.linspace(-0.35, 0.35, side)
        A, B = np.meshgrid(ab, ab, indexing="ij")
        g = np.zeros((side * side, 6))
        g[:, 2], g[:, 3], g[:, 4] = 1.4, A.ravel(), B.ravel()
        g = g[ws.inside(g)]
        poses.append(g)
        sets += ["tilt_centre"] * len(g)
    have = sum(len(p) for p in poses)
    poses.append(np.array([(0.0, 0.0, 1.4, 0.0, 0.0, 0.0)]))  # the nominal pose, always
    sets.append("nominal")
    rest = max(0, n - have - 1)
    poses.append(ws.sample_inside(rest, rng))
    sets += ["random"] * rest
    return np.concatenate(poses)[:max(n, 1)], sets[:max(n, 1)]


def _key(poses: np.ndarray, payloads: tuple[float, ...]) -> str:
    h = hashlib.sha256(np.ascontiguousarray(poses).tobytes() + repr(payloads).encode())
    return h.hexdigest()[:16]


def _write_csv(path: Path, rows: list[dict], columns: list[str]) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    with tmp.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
        f.flush()
        os.fsync(f.fileno())
    tmp.replace(path)


def linear_map(client, poses: np.ndarray, out: Path, chunk: int, log: Callable[[str], None]) -> dict:
    """Run the missing chunks as Dask tasks; each chunk's rows land in out/linear_chunks/<key>.csv."""
    from distributed import as_completed

    folder = out / "linear_chunks"
    folder.mkdir(parents=True, exist_ok=True)
    chunks = [poses[i:i + chunk] for i in range(0, len(poses), chunk)]
    keys = [_key(c, PAYLOADS) for c in chunks]
    todo = [i for i, k in enumerate(keys) if not (folder / f"{k}.csv").is_file()]
    if len(todo) < len(chunks):
        log(f"resuming: {len(chunks) - len(todo)} of {len(chunks)} linear-map chunks stored in {folder}")
    t0 = time.perf_counter()
    task_time = 0.0
    futures = {client.submit(_timed_chunk, chunks[i], PAYLOADS, pure=False): i for i in todo}
    for done in as_completed(list(futures), loop=client.loop):
        rows, dt = done.result()
        i = futures[done]
        task_time += dt
        _write_csv(folder / f"{keys[i]}.csv", rows, list(COLUMNS))
        log(f"linear map: chunk {i + 1}/{len(chunks)} ({len(chunks[i])} poses, {dt:.1f} s)")
    wall = time.perf_counter() - t0
    return {"chunks": len(chunks), "chunks_run": len(todo), "wall_s": wall, "task_s": task_time,
            "poses_per_chunk": chunk, "keys": keys}


def _timed_chunk(poses: np.ndarray, payloads: tuple[float, ...]) -> tuple[list[dict], float]:
    t = time.perf_counter()
    rows = chunk_rows(poses, payloads)
    return rows, time.perf_counter() - t


def run(opts: Options, log: Callable[[str], None] | None = None) -> dict:
    """The study (one writer of `opts.out` at a time: `harness.folder_lock`); returns what study.json
    records."""
    log = log or (lambda text: print(text, file=sys.stderr, flush=True))
    if opts.poses < 1 or opts.cosim < 0:
        raise HarnessError("--poses must be >= 1 and --cosim >= 0", "studies.workspace")
    archives = [scenario_path(s) for s in SCENARIOS]
    missing = [str(a) for a in archives if not a.is_file()]
    if opts.cosim and missing:
        raise HarnessError(f"scenario archive not built: {missing[0]} (run `make build`)",
                           "studies.workspace")
    from harness.folder_lock import folder_lock

    with folder_lock(opts.out, "studies.workspace", log=log):
        return _run(opts, archives, log)


def _run(opts: Options, archives: list[Path], log: Callable[[str], None]) -> dict:
    out = opts.out
    t_start = time.perf_counter()
    record: dict = {"poses": opts.poses, "payloads": list(PAYLOADS), "cosim_requested": opts.cosim,
                    "workers": opts.workers, "scheduler": opts.scheduler}
    # the workspace: volume (6-D and position at zero orientation)
    rng = np.random.default_rng(SEED)
    t = time.perf_counter()
    vols = {name: ws.volume(opts.volume_samples, rng, fixed).__dict__
            for name, fixed in (("6d", False), ("position", True))}
    record["volume"] = vols
    record["volume_s"] = time.perf_counter() - t
    t = time.perf_counter()
    poses, sets = pose_set(opts.poses)
    record["pose_set_s"] = time.perf_counter() - t
    from harness.sweep.cluster import dask_client

    with dask_client(opts.scheduler, opts.workers) as client:
        record["workers_connected"] = len(client.scheduler_info(n_workers=-1)["workers"])
        lm = linear_map(client, poses, out, opts.chunk, log)
        rows = _collect(out, lm.pop("keys"), sets, opts.chunk)
        _write_csv(out / "linear_map.csv", rows, [*COLUMNS, "set"])
        record["linear_map"] = lm | {"rows": len(rows)}
        log(f"linear map: {len(rows)} rows in {out / 'linear_map.csv'} ({lm['wall_s']:.1f} s)")
        table = columns_of(rows)
        cosim_rows = _cosim(client, table, archives, out, opts, record, log) if opts.cosim else []
    from studies.workspace import figures
    from studies.workspace.cosim import rerun, worst_rows

    t = time.perf_counter()
    traces = rerun(worst_rows(cosim_rows), out / "traces", opts.stop_time) if cosim_rows else []
    record["traces_s"] = time.perf_counter() - t
    t = time.perf_counter()
    record["figures"] = [str(p) for p in figures.draw_all(out, table, cosim_rows, traces)]
    record["figures_s"] = time.perf_counter() - t
    record["wall_s"] = time.perf_counter() - t_start
    (out / "study.json").write_text(json.dumps(record, indent=1, default=float) + "\n", encoding="utf-8")
    from studies.workspace.summary import write

    log(f"summary: {write(out)}")
    return record


def _collect(out: Path, keys: list[str], sets: list[str], chunk: int) -> list[dict]:
    rows: list[dict] = []
    for i, k in enumerate(keys):
        chunk_sets = sets[i * chunk:(i + 1) * chunk]
        stored = read_csv_rows(out / "linear_chunks" / f"{k}.csv")
        for j, r in enumerate(stored):
            r["set"] = chunk_sets[j // (2 * len(PAYLOADS))]
        rows += stored
    return rows


def _cosim(client, table: dict, archives: list[Path], out: Path, opts: Options, record: dict,
           log: Callable[[str], None]) -> list[dict]:
    """Plan the sample, run it with `harness sweep` on the same cluster, write cosim.csv."""
    from harness.sweep import run_sweep

    n_planned = math.ceil(opts.cosim / len(SCENARIOS))
    planned = plan(table, n_planned, np.random.default_rng(SEED))
    _write_csv(out / "cosim_plan.csv", planned, list(planned[0]))
    spec = out / "cosim_spec.toml"
    write_spec(planned, spec, opts.stop_time)
    t = time.perf_counter()
    result = run_sweep(archives, spec, out / "sweep", scheduler=client.scheduler.address,
                       ship_archive=opts.scheduler is not None, progress=False, log=log)
    record["cosim"] = {"planned_variants": len(planned), "rows": result.n_variants,
                       "run": result.n_run, "skipped": result.n_skipped, "ok": result.n_ok,
                       "failed": result.n_failed, "wall_s": time.perf_counter() - t,
                       "run_s": result.run_time, "workers": result.workers,
                       "task_s": sum(float(r.get("wall_time_s") or 0) for r in result.rows)}
    rows = merge(planned, result.rows)
    if rows:
        _write_csv(out / "cosim.csv", rows, list(rows[0]))
    log(f"co-simulation: {len(rows)} rows in {out / 'cosim.csv'}")
    return rows
