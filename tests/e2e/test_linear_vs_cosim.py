"""The linearised analysis against the nonlinear co-simulation: a step small enough to keep the spools
out of saturation decays at the rate of the linear closed loop's slowest pole."""

from __future__ import annotations

import numpy as np
import pytest

from buildtools.build import scenario_path
from fmus.controllers.design.gains import DEFAULT_FORCE_GAINS
from fmus.controllers.design.linear_analysis import closed_loop_poles, linear_model
from harness.recorder import read_csv
from harness.run import RunOptions, run_scenario


def test_small_step_decays_at_the_slowest_linear_pole(tmp_path):
    archive = scenario_path("step_force_ff")
    if not archive.exists():
        pytest.skip(f"{archive} not built: run `make build`")
    options = RunOptions(
        stop_time=0.2, output=tmp_path / "small.csv", progress=False,
        variables=["platform.z", "setpoint.*_d"],
        sets=["setpoint.z_1=1.40002"],  # 20 um: about 1 % of the paper's move, no spool saturation
    )
    result = run_scenario(archive, options)
    cols = read_csv(result.output)
    t, z = np.asarray(cols["time"]), np.asarray(cols["platform.z"])
    tail = (t >= 0.15) & (t <= 0.19)  # 50 .. 90 ms after the step: the slowest mode is left
    error = np.abs(z[tail] - z[-1])
    assert error.min() > 1e-11  # well above round-off, so the fit sees the mode, not noise
    decay = -np.polyfit(t[tail], np.log(error), 1)[0]
    poles = closed_loop_poles(linear_model(), "force", DEFAULT_FORCE_GAINS)
    slowest = -poles.real.max()
    assert decay == pytest.approx(slowest, rel=0.15)
