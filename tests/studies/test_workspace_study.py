"""`python -m studies.workspace` end to end at a tiny size on a 2-process LocalCluster, interrupted and
resumed; and the linear map's prediction against the co-simulation at a few poses."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.studies.conftest import REPO, archive_path

CMD = [sys.executable, "-m", "studies.workspace", "--poses", "12", "--cosim", "6", "--workers", "2",
       "--stop-time", "0.2", "--volume-samples", "20000", "--chunk-poses", "2"]


def _rows(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _run(out: Path, timeout: float = 240) -> subprocess.CompletedProcess:
    return subprocess.run([*CMD, "--out", str(out)], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout)


def test_study_runs_end_to_end_resumes_and_agrees_with_the_linear_map(tmp_path):
    for name in ("step_rate", "step_force", "step_force_ff"):
        archive_path(name)
    out = tmp_path / "study"
    proc = subprocess.Popen([*CMD, "--out", str(out)], cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    results = out / "sweep" / "results.csv"
    deadline = time.monotonic() + 180
    try:  # interrupt once the linear map is stored and the first co-simulated row is in
        while time.monotonic() < deadline and proc.poll() is None:
            if results.is_file() and len(_rows(results)) >= 1:
                break
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    chunks = sorted((out / "linear_chunks").glob("*.csv"))
    assert len(chunks) == 6, "the linear map (6 chunks of 2 poses) is stored before the co-simulation"
    before = {p.name: p.stat().st_mtime_ns for p in chunks}
    done_before = {r["key"]: r["wall_time_s"] for r in _rows(results)}
    assert 1 <= len(done_before) < 6, "killed part-way through the co-simulated sample"

    res = _run(out)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "resuming: 6 of 6 linear-map chunks" in res.stderr
    assert f"resuming: {len(done_before)} of 6 variants" in res.stderr
    assert {p.name: p.stat().st_mtime_ns for p in (out / "linear_chunks").glob("*.csv")} == before
    after = {r["key"]: r["wall_time_s"] for r in _rows(results)}
    assert len(after) == 6 and all(after[k] == v for k, v in done_before.items())  # none redone

    lin = _rows(out / "linear_map.csv")
    assert len(lin) == 12 * 3 * 2 and {r["scheme"] for r in lin} == {"rate", "force"}
    cos = _rows(out / "cosim.csv")
    assert len(cos) == 6 and all(r["status"] == "ok" for r in cos)
    for name in ("workspace_slices.png", "degradation.png", "cosim_vs_linear.png", "worst_trajectories.png",
                 "study.json", "summary.md"):
        assert (out / name).is_file()
    # the linear prediction against the co-simulation (force schemes settle well inside 0.2 s)
    for r in cos:
        if r["scheme"] != "force":
            continue
        assert float(r["settling_time"]) == pytest.approx(float(r["lin_settling_time"]), rel=0.25)
        if r["scenario"] == "step_force":  # the sag: held load over the position gain
            assert float(r["steady_state_error"]) == pytest.approx(float(r["lin_steady_state_error"]),
                                                                   rel=0.05)
        else:
            assert abs(float(r["steady_state_error"])) < 0.02 * float(r["move_size"])
    assert any(math.isfinite(float(r["lin_settling_time"])) for r in cos if r["scheme"] == "rate")
    assert np.isfinite([float(r["lin_gain_margin"]) for r in cos]).all()


def test_study_runs_on_an_existing_cluster_given_by_scheduler(tmp_path):
    for name in ("step_rate", "step_force", "step_force_ff"):
        archive_path(name)
    from distributed import LocalCluster

    out = tmp_path / "remote"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        cmd = [sys.executable, "-m", "studies.workspace", "--poses", "4", "--cosim", "3", "--out", str(out),
               "--scheduler", cluster.scheduler_address, "--stop-time", "0.1", "--volume-samples", "5000",
               "--chunk-poses", "2"]
        res = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stderr[-2000:]
    record = json.loads((out / "study.json").read_text())
    assert record["workers_connected"] == 2 and record["scheduler"] == cluster.scheduler_address
    assert len(_rows(out / "linear_map.csv")) == 4 * 3 * 2
    assert [r["status"] for r in _rows(out / "cosim.csv")] == ["ok"] * 3
