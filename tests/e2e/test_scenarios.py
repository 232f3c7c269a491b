"""The scenario sources in ssp/ and the built archives: in sync with the generator, schema-valid, one
geometry for plant and controller, and a start at rest."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from e2e_support import run_cli

from buildtools.build import SCENARIOS, SSP_SOURCES, scenario_path
from fmus.common.geometry_table import GEOMETRY_NAMES
from harness.errors import Problem
from harness.recorder import read_csv
from harness.ssp import read_ssv


def test_sources_are_what_the_generator_writes():
    proc = subprocess.run([sys.executable, str(SSP_SOURCES / "generate.py"), "--check"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_geometry_is_the_same_in_every_parameter_file():
    problems: list[Problem] = []
    geometry = {}
    for path in sorted(SSP_SOURCES.glob("*.ssv")):
        values = {p.name: p.value for p in read_ssv(path, path.name, problems).parameters}
        if "base_radius" in values:
            geometry[path.name] = tuple(values[n] for n in GEOMETRY_NAMES)
    assert problems == []
    assert {"platform.ssv", "rate_controller.ssv", "force_controller.ssv"} <= set(geometry)
    assert len(set(geometry.values())) == 1


def _archive(name: str):
    path = scenario_path(name)
    if not path.exists():
        pytest.skip(f"{path} not built: run `make build`")
    return path


@pytest.mark.parametrize("name", SCENARIOS)
def test_built_archive_validates(name):
    proc = run_cli("validate", _archive(name))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    info = run_cli("info", _archive(name))
    assert info.returncode == 0 and "actuator6" in info.stdout and "platform" in info.stdout


@pytest.mark.parametrize("name", SCENARIOS)
def test_the_platform_starts_at_rest_holding_its_load(name, tmp_path):
    """Before the move the actuators hold the load each limb carries (init_mode 2 from F_hold); the
    rate scheme then stays put, the force scheme without feed-forward sinks to its PD sag."""
    out = tmp_path / "hold.csv"
    proc = run_cli("run", _archive(name), "--stop-time", "0.01", "--output", out, "--quiet",
                   "--variables", "platform.z,platform.vz,actuator*.F,platform.F_hold[[]*")
    assert proc.returncode == 0, proc.stderr
    cols = read_csv(out)
    F = np.array([cols[f"actuator{k}.F"][0] for k in range(1, 7)])
    F_hold = np.array([cols[f"platform.F_hold[{k}]"][0] for k in range(1, 7)])
    np.testing.assert_allclose(F, F_hold, rtol=1e-9)
    assert np.ptp(F_hold) > 100.0  # the off-centre payload loads the limbs differently
    assert abs(cols["platform.vz"][1]) < 1e-6  # no jolt at the first step
