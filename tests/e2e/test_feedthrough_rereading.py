"""A master that reads every output after setting inputs (and before and after doStep) sees
consistent feed-through values and runs the same trajectory, bit for bit, as a plain
set / doStep / get master: in process (the FMU classes) and through the built FMUs (fmpy)."""

import dataclasses
import zipfile

import numpy as np
import pytest
from rereading_master import AdapterInstance, FmpyInstance, network_from_folder, network_from_sources, run

from buildtools.build import scenario_path

#: (steps, step in s): past the feed-forward window (0.03 .. 0.08 s) and into the move, at the step
#: where this plain Jacobi master with the hold is accurate (the archives' own steps are set for the
#: default coupling and feed-through resolution, README Accuracy)
STEPS = {"step_rate": (240, 5e-4), "step_force": (900, 1e-4), "step_force_ff": (900, 1e-4)}


def _assert_same_run(network, backend, scenario):
    n, step = STEPS[scenario]
    network = dataclasses.replace(network, step=step)
    plain = run(network, backend, n, reread=False)
    rereading = run(network, backend, n, reread=True)
    assert rereading.findings[:5] == [], f"{len(rereading.findings)} findings"
    assert plain.columns == rereading.columns
    assert np.array_equal(plain.rows, rereading.rows)  # bit for bit (no NaN in a good run)
    col = {c: i for i, c in enumerate(plain.columns)}
    if scenario == "step_force_ff":  # the window was passed: the weight estimate is in use
        assert plain.rows[-1, col["controller.ff_z"]] == pytest.approx(2822, rel=0.01)
    return plain


@pytest.mark.parametrize("scenario", list(STEPS))
def test_adapters_in_process(scenario, tmp_path):
    _assert_same_run(network_from_sources(scenario, tmp_path / scenario), AdapterInstance, scenario)


@pytest.mark.fmu
@pytest.mark.parametrize("scenario", list(STEPS))
def test_built_fmus_through_fmpy(scenario, tmp_path):
    archive = scenario_path(scenario)
    if not archive.exists():
        pytest.skip(f"{archive} not built: run `make build`")
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(tmp_path / scenario)
    _assert_same_run(network_from_folder(tmp_path / scenario), FmpyInstance, scenario)
