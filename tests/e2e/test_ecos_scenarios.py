"""Interoperability: Ecos (pip ecospy, NTNU's C++ SSP engine) runs every built scenario unchanged with
the one option `parameterSet = scenario` and matches harness --algorithm jacobi.

Ecos steps every component from the values of the previous communication point (as Jacobi does) but
counts time as a running sum t += h (0.12000000000000241 after 1200 steps of 1e-4 s where harness has
0.12). Time enters the FMUs only through fmus.common.time_rule (the setpoint's step, the feed-forward
window), whose 1 ns tolerance absorbs that rounding, so the trajectories must be EQUAL, not merely
close: before that rule the feed-forward window lost two samples in Ecos and z differed by 2.2 um.
After it sets new inputs, Ecos reads the outputs again: the controllers' feed-through outputs it
records at t_k are the law at the inputs of t_k, which harness's Jacobi outputs one point later
(after doStep(t_k)); they are compared with that shift.
"""

import csv
import shutil
import subprocess
import sys
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

import numpy as np
import pytest
from e2e_support import run_cli

from buildtools.build import scenario_path
from buildtools.ssp_write import PARAMETER_SET_NAME
from harness.recorder import read_csv

HERE = Path(__file__).resolve().parent
POSE = [f"platform.{a}" for a in ("x", "y", "z", "alpha", "beta", "gamma")]
#: (scenario, step, stop): past the feed-forward window (0.03 .. 0.08 s) and the move at 0.1 s
RUNS = [("step_rate", 5e-4, 0.12), ("step_force", 1e-4, 0.12), ("step_force_ff", 1e-4, 0.12)]
STATE = {"step_rate": [], "step_force": ["controller.ff_z"], "step_force_ff": ["controller.ff_z"]}
FEEDTHROUGH = {"step_rate": ["controller.i[1]"], "step_force": ["controller.xs[1]"],
               "step_force_ff": ["controller.xs[1]"]}


def _archive_for_ecos(scenario: str) -> Path:
    for package in ("ecospy", "tbb"):
        try:
            distribution(package)
        except PackageNotFoundError:
            pytest.skip(f"Ecos needs pip {package} (the test extra installs it)")
    archive = scenario_path(scenario)
    if not archive.exists():
        pytest.skip(f"{archive} not built: run `make build`")
    return archive


def _dist_file(package: str, path_end: str) -> Path:
    """A file installed by `package` whose path ends with `path_end`."""
    return Path(next(f for f in distribution(package).files if str(f).endswith(path_end)).locate())


@pytest.mark.fmu
@pytest.mark.parametrize(("scenario", "step", "stop"), RUNS)
def test_scenario_in_ecos_equals_jacobi(scenario, step, stop, tmp_path):
    archive = _archive_for_ecos(scenario)
    same_row = [*POSE, "setpoint.z_d", "actuator1.p1", "actuator1.p2", *STATE[scenario]]
    names = same_row + FEEDTHROUGH[scenario]
    ecos_csv = tmp_path / "ecos.csv"
    proc = subprocess.run(
        [sys.executable, str(HERE / "ecos_run.py"), str(archive), repr(step), repr(stop), PARAMETER_SET_NAME,
         str(ecos_csv), *names],
        capture_output=True, text=True, timeout=300,
    )
    n = round(stop / step)
    assert f"complete {n + 1}" in proc.stdout, (proc.returncode, proc.stderr[-2000:])
    assert proc.returncode == 0, proc.stderr[-2000:]  # and it leaves the process cleanly
    ecos = read_csv(ecos_csv)
    out = tmp_path / "jacobi.csv"
    run = run_cli("run", archive, "--algorithm", "jacobi", "--coupling", "zoh", "--feedthrough", "off",
                  "--step", repr(step), "--stop-time", repr(stop),
                  "--output", out, "--quiet", "--variables", ",".join(names))
    assert run.returncode == 0, run.stderr
    ours = read_csv(out)
    assert len(ecos["time"]) == len(ours["time"]) == n + 1
    assert max(abs(a - b) for a, b in zip(ecos["time"], ours["time"], strict=True)) < 1e-12
    assert ours["platform.z"][-1] > 1.4001  # the move (1.400 -> 1.402 m at 0.1 s) is under way
    for name in same_row:
        assert np.array_equal(ecos[name], ours[name]), name  # every point, bit for bit
    for name in FEEDTHROUGH[scenario]:
        assert np.array_equal(ecos[name][:-1], ours[name][1:]), name
    if scenario == "step_force_ff":
        assert ecos["controller.ff_z"][-1] == pytest.approx(2822, rel=0.01)  # gravity_ff applied


@pytest.mark.fmu
def test_ecos_command_line_recipe(tmp_path):
    """docs/HOSTS.md's recipe: the wheel's `ecos` binary (copied: it lacks execute bits), libtbb
    on the library path, the non-Python-host environment, `--parameterSet scenario`. Its CSV has
    6 decimals, so it is compared with Jacobi to 1e-6 (the gravity feed-forward must be on)."""
    archive = _archive_for_ecos("step_force_ff")
    exe = tmp_path / "ecos"
    shutil.copy(_dist_file("ecospy", "binaries/ecos"), exe)
    exe.chmod(0o755)
    # no Python variable: the FMUs start the interpreter their build recorded; Ecos needs libtbb
    env = {"PATH": "/usr/bin:/bin", "LD_LIBRARY_PATH": str(_dist_file("tbb", "/libtbb.so.12").parent)}
    stop = 0.09  # past the feed-forward window
    # the CLI steps while its summed time + h <= stopTime: 0.0899 + 1e-4 > 0.09, so ask half a step more
    proc = subprocess.run(
        [str(exe), "simulate", "--path", str(archive), "--stepSize", "1e-4",
         "--stopTime", repr(stop + 0.5e-4), "--parameterSet", PARAMETER_SET_NAME, "-l", "warn"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300,
    )
    result = tmp_path / "step_force_ff.csv"
    assert result.exists(), (proc.returncode, proc.stderr[-2000:])
    with open(result) as f:
        rows = list(csv.reader(f, skipinitialspace=True))
    assert proc.returncode == 0, proc.stderr[-2000:]
    last = dict(zip(rows[0], rows[-1], strict=True))
    assert len(rows) == 902 and abs(float(last["time"]) - stop) < 1e-9, (len(rows), last["time"])
    assert last["controller::gravity_ff[BOOL]"] == "1" and last["actuator1::valve_type[INT]"] == "2"
    k = int(last["iterations"])
    out = tmp_path / "jacobi.csv"
    names = ["platform.z", "platform.x", "controller.ff_z"]
    run = run_cli("run", archive, "--algorithm", "jacobi", "--coupling", "zoh", "--feedthrough", "off",
                  "--step", "1e-4", "--stop-time", repr(stop), "--output", out,
                  "--quiet", "--variables", ",".join(names))
    assert run.returncode == 0, run.stderr
    ours = read_csv(out)
    for name in names:
        ecos_value = float(last[name.replace(".", "::", 1) + "[REAL]"])
        assert ecos_value == pytest.approx(ours[name][k], abs=1e-6), name
    assert float(last["controller::ff_z[REAL]"]) == pytest.approx(2822, rel=0.01)
