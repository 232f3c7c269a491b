"""`harness run / info / validate` end to end on archives of toy FMUs (subprocess CLI)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from e2e_support import run_cli

from harness.recorder import read_csv

TAU, K, A, T_STEP, H = 0.05, 2.0, 0.5, 0.1, 0.01


def _lag(t: np.ndarray, t_seen: float, target: float) -> np.ndarray:
    """Exact first-order lag response to a step of `target` held from t_seen on."""
    return np.where(t >= t_seen + 1e-9, target * (1 - np.exp(-(t - t_seen) / TAU)), 0.0)


def test_run_gauss_seidel_matches_the_analytic_chain(chain_ssp: Path):
    # the hold: the analytic response of a step seen at a communication point (the default
    # midpoint coupling averages the gain's jump over the step it happens in)
    proc = run_cli("run", chain_ssp, "--coupling", "zoh", "--quiet")
    assert proc.returncode == 0, proc.stderr
    out = chain_ssp.with_suffix(".csv")  # default: next to the archive
    assert f"wrote {out}" in proc.stdout
    assert "real-time factor" in proc.stdout and "wall time" in proc.stdout
    assert "order src, gain, lag" in proc.stdout
    cols = read_csv(out)
    assert list(cols) == ["time", "src.y", "gain.y", "lag.y"]
    t = cols["time"]
    assert len(t) == 101 and t[0] == 0.0 and t[-1] == 1.0
    np.testing.assert_array_equal(t, np.arange(101) * H)  # t_k = k*h exactly, not a running sum
    np.testing.assert_array_equal(cols["gain.y"], np.where(t >= T_STEP - 1e-9, K * A, 0.0))
    # Gauss-Seidel: the lag steps from 0.09 with the gain's value at 0.1
    np.testing.assert_allclose(cols["lag.y"], _lag(t, T_STEP - H, K * A), rtol=0, atol=1e-12)


def test_run_jacobi_delays_each_connection_by_one_step(chain_ssp: Path, tmp_path: Path):
    out = tmp_path / "j.csv"
    proc = run_cli("run", chain_ssp, "--algorithm", "jacobi", "--coupling", "zoh", "--feedthrough", "off",
                   "--output", out,
                   "--quiet")
    assert proc.returncode == 0, proc.stderr
    cols = read_csv(out)
    t = cols["time"]
    np.testing.assert_array_equal(cols["gain.y"], np.where(t >= T_STEP + H - 1e-9, K * A, 0.0))
    np.testing.assert_allclose(cols["lag.y"], _lag(t, T_STEP + H, K * A), rtol=0, atol=1e-12)


def test_run_options_interval_variables_set_stop_step_and_plot(chain_ssp: Path, tmp_path: Path):
    out, png = tmp_path / "o.csv", tmp_path / "o.png"
    proc = run_cli(
        "run",
        chain_ssp,
        "--output",
        out,
        "--interval",
        "0.05",
        "--variables",
        "lag.y,gain.[uy]",
        "--set",
        "gain.k=3",
        "--set",
        "lag.tau=0.02",
        "--stop-time",
        "0.5",
        "--step",
        "0.005",
        "--coupling",
        "zoh",
        "--plot",
        png,
        "--quiet",
    )
    assert proc.returncode == 0, proc.stderr
    cols = read_csv(out)
    assert list(cols) == ["time", "lag.y", "gain.u", "gain.y"]  # an input is recorded too
    assert cols["gain.u"][-1] == A
    np.testing.assert_allclose(cols["time"], np.arange(11) * 0.05, rtol=0, atol=1e-15)
    assert cols["gain.y"][-1] == 3 * A
    t_end = 0.5
    expected = 3 * A * (1 - math.exp(-(t_end - (T_STEP - 0.005)) / 0.02))
    assert abs(cols["lag.y"][-1] - expected) < 1e-12
    assert png.stat().st_size > 1000 and png.read_bytes()[:4] == b"\x89PNG"


def test_run_unpacked_folder_and_multi_rate_step_size_hint(chain_folder, tmp_path: Path):
    folder = chain_folder(gain_step=0.03)
    out = tmp_path / "m.csv"
    proc = run_cli("run", folder, "--output", out, "--quiet")
    assert proc.returncode == 0, proc.stderr
    cols = read_csv(out)
    t, g = cols["time"], cols["gain.y"]
    # the gain steps at 0, 0.03, 0.06, 0.09, ... and publishes at the end of its step: the source's
    # step at 0.1 is first seen by the step from 0.09 (published at 0.12)
    assert np.all(g[t < 0.12 - 1e-9] == 0.0) and np.all(g[t > 0.12 - 1e-9] == K * A)


def test_info_lists_components_parameters_connections(chain_ssp: Path):
    proc = run_cli("info", chain_ssp)
    assert proc.returncode == 0, proc.stderr
    for text in (
        "src: ToySource (resources/ToySource.fmu)",
        "parameter k = 2.0",
        "parameter tau = 0.05",
        "src.y -> gain.u",
        "gain.y -> lag.u",
        "gauss-seidel order: src, gain, lag",
        "step 0.01 s",
    ):
        assert text in proc.stdout, proc.stdout


def test_validate_a_good_archive(chain_ssp: Path):
    proc = run_cli("validate", chain_ssp)
    assert proc.returncode == 0 and "valid" in proc.stdout, proc.stdout + proc.stderr


_LIBCOSIM = """
import sys, zipfile, tempfile
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_ssp_file(ssp_path=sys.argv[1])
obs = CosimObserver.create_last_value()
ex.add_observer(observer=obs)
idx = {s.name.decode(): s.index for s in ex.slave_infos()}
ex.simulate_until(target_time=int(0.5e9))
print(repr(obs.last_real_values(slave_index=idx["lag"], variable_references=[5])[0]))
"""


def test_libcosim_reads_the_archive_and_agrees_with_jacobi(chain_ssp: Path, tmp_path: Path):
    """Interoperability: libcosim (fixed-step, Jacobi-like) runs the same archive to the same numbers."""
    import subprocess
    import sys
    import zipfile

    pytest.importorskip("libcosimpy")
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(chain_ssp) as zf:
        zf.extractall(folder)
    proc = subprocess.run(
        [sys.executable, "-c", _LIBCOSIM, str(folder)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    lag_libcosim = float(proc.stdout.strip().splitlines()[-1])
    out = tmp_path / "j.csv"
    run = run_cli("run", chain_ssp, "--algorithm", "jacobi", "--coupling", "zoh", "--feedthrough", "off",
                  "--stop-time", "0.5",
                  "--output", out, "--quiet")
    assert run.returncode == 0, run.stderr
    assert abs(read_csv(out)["lag.y"][-1] - lag_libcosim) < 1e-12
