"""Interoperability: libcosim runs the built step_force archive to the numbers of harness --algorithm
jacobi at the same step (both exchange values at the communication points only)."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from e2e_support import run_cli

from buildtools.build import scenario_path
from harness.recorder import read_csv

HERE = Path(__file__).resolve().parent
VARIABLES = ("x", "y", "z", "alpha", "beta", "gamma")


def test_step_force_in_libcosim_agrees_with_jacobi(tmp_path):
    pytest.importorskip("libcosimpy")
    archive = scenario_path("step_force")
    if not archive.exists():
        pytest.skip(f"{archive} not built: run `make build`")
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(folder)
    stop = "0.15"  # past the move at 0.1 s
    proc = subprocess.run(
        [sys.executable, str(HERE / "libcosim_last_values.py"), str(folder), stop, "platform",
         "PlatformDynamics", *VARIABLES],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    libcosim = [float(v) for v in proc.stdout.split()]
    out = tmp_path / "jacobi.csv"
    run = run_cli("run", archive, "--algorithm", "jacobi", "--coupling", "zoh", "--feedthrough", "off",
                  "--stop-time", stop, "--output", out, "--quiet",
                  "--variables", ",".join(f"platform.{v}" for v in VARIABLES))
    assert run.returncode == 0, run.stderr
    ours = read_csv(out)
    assert ours["time"][-1] == pytest.approx(float(stop), abs=1e-12)
    assert ours["platform.z"][-1] > 1.4015  # the move happened
    for name, value in zip(VARIABLES, libcosim, strict=True):
        assert ours[f"platform.{name}"][-1] == pytest.approx(value, rel=1e-9, abs=1e-12), name
