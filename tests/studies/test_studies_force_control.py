"""The force-control scenarios (issue 15) against the monolithic reference, which now models the
Environment and the WrenchSetpoint: the co-simulated contact follows it, and the one difference in
the held force is the feed-forward sample (the Gauss-Seidel master gives the controller the actuator
forces of t + h, after one step of unloading)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harness.run import RunOptions, run_scenario
from studies.monolithic import MonolithicModel
from studies.scenario_values import read_system


@pytest.fixture(scope="module")
def contact_runs(tmp_path_factory, built_archive) -> tuple[dict, dict, MonolithicModel]:
    archive = built_archive("contact_force")
    model = MonolithicModel(read_system(archive))
    reference = model.simulate(rtol=1e-7, interval=1e-3).columns()
    out = tmp_path_factory.mktemp("contact") / "contact_force.csv"
    variables = ["platform.*", "environment.*", "controller.ff_z", "setpoint.*_d"]
    run_scenario(archive, RunOptions(output=out, progress=False, interval=1e-3, variables=variables))
    data = np.genfromtxt(out, delimiter=",", names=True, deletechars="")
    return {n: data[n] for n in data.dtype.names}, reference, model


def test_contact_co_simulation_follows_the_monolithic_reference(contact_runs):
    cosim, reference, _ = contact_runs
    t = cosim["time"]
    np.testing.assert_allclose(reference["time"], t, atol=1e-12)
    hold = (t >= 0.3) & (t <= 0.45)
    force_c, force_m = cosim["environment.normal_force"], reference["environment.normal_force"]
    assert np.max(np.abs(force_c[hold] - force_m[hold])) < 0.01 * 2000.0
    assert np.max(np.abs(cosim["platform.z"] - reference["platform.z"])) < 20e-6
    assert np.max(np.abs(cosim["platform.x"] - reference["platform.x"])) < 0.5e-6


def test_the_held_force_bias_is_the_feed_forward_sample(contact_runs):
    """The reference's weight estimate is the exact initial load; the co-simulation's is lower by what
    the actuators shed during the first step, and the held force is lower by the same amount."""
    cosim, reference, model = contact_runs
    t = cosim["time"]
    hold = (t >= 0.3) & (t <= 0.45)
    estimate_gap = model.w_ff_point[2] - cosim["controller.ff_z"][-1]
    force_gap = np.mean(reference["environment.normal_force"][hold] - cosim["environment.normal_force"][hold])
    assert estimate_gap > 1.0
    assert force_gap == pytest.approx(estimate_gap, rel=0.05)
    assert abs(np.mean(reference["environment.normal_force"][hold]) - 2000.0) < 0.002 * 2000.0


def test_a_point_window_outside_the_start_is_refused(tmp_path: Path, built_archive):
    archive = built_archive("contact_force")
    spec = read_system(archive, ["controller.t_ff_start=0.01", "controller.t_ff_end=0.01"])
    with pytest.raises(ValueError, match="start time alone"):
        MonolithicModel(spec)
