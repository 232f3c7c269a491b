"""The calibrated scenarios (paper_step_rate, paper_step_force) against the numbers the README states,
and the edge of stability of both schemes at the calibrated parameters: the linearised analysis puts
it at a gain factor, the co-simulation must decay just below and grow just above it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from buildtools.build import scenario_path
from fmus.controllers.design.linear_analysis import gain_margin, linear_model, scaled_gains
from harness.recorder import read_csv
from harness.run import RunOptions, run_scenario
from studies.calibration import TARGET, TOLERANCE
from studies.paper_set import CALIBRATED_FORCE_GAINS, CALIBRATED_RATE_GAINS, calibrated_parameters
from studies.tuning import TWIST_COLUMNS, gain_sets, growth_ratio

README = Path(__file__).resolve().parents[2] / "README.md"
#: the column of the README's results table that holds the calibrated set's numbers
CALIBRATED_COLUMN = "calibrated set, paper's rule"


def readme_number(row_start: str) -> float:
    """The first number of the calibrated column in the README table row that starts with `row_start`."""
    lines = README.read_text().splitlines()
    header = next(line for line in lines if CALIBRATED_COLUMN in line and line.startswith("|"))
    col = [c.strip() for c in header.split("|")].index(CALIBRATED_COLUMN)
    row = next(line for line in lines if line.startswith(f"| {row_start}"))
    return float([c.strip() for c in row.split("|")][col].split()[0])


def _archive(name: str) -> Path:
    path = scenario_path(name)
    if not path.exists():
        pytest.skip(f"{path} not built: run `make build`")
    return path


@pytest.fixture(scope="module")
def calibrated_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper_calibrated")
    runs = {}
    # rate: settles ~0.12 s after the move at 0.1 s, so 0.4 s shows it settled (the archive runs 0.6 s)
    for name, stop in (("paper_step_rate", 0.4), ("paper_step_force", 0.4)):
        runs[name] = run_scenario(_archive(name), RunOptions(
            stop_time=stop, output=out / f"{name}.csv", progress=False,
            variables=["platform.x", "platform.y", "platform.z", "setpoint.*_d"])).metrics.step
    return runs


def test_calibration_target_and_readme_numbers(calibrated_runs):
    rate = calibrated_runs["paper_step_rate"].settling_time
    assert abs(rate / TARGET - 1) <= TOLERANCE  # the paper's 0.122 s, within 10 %
    assert rate == pytest.approx(readme_number('rate scheme, "final position obtained"'), abs=1.5e-3)


def test_force_prediction_and_improvement_are_the_readme_numbers(calibrated_runs):
    rate = calibrated_runs["paper_step_rate"].settling_time
    force = calibrated_runs["paper_step_force"].settling_time
    assert force == pytest.approx(readme_number('force scheme, "final z-position reached"'), abs=1.5e-3)
    assert 100 * (1 - force / rate) == pytest.approx(readme_number("improvement"), abs=1.5)


#: gain factors relative to the linear edge of stability at which the co-simulation is checked
BELOW, ABOVE = 0.9, 1.1


# The force scheme runs at a quarter of its scenario step: at 1e-4 s the sampled force loop's one-step
# delay moves the co-simulated edge to 0.85 .. 0.9 of the linear one (measured: decays at 0.85, grows
# at 0.9); at 2.5e-5 s it decays at 0.95 and grows at 1.05, so the difference is the sampling, not
# the linearisation (README).
@pytest.mark.parametrize("scheme,archive,stop,window,step", [
    ("rate", "paper_step_rate", 0.7, 0.2, None), ("force", "paper_step_force", 0.4, 0.1, 2.5e-5)])
def test_linear_and_cosim_agree_on_the_edge_of_stability(tmp_path, scheme, archive, stop, window, step):
    gains = CALIBRATED_RATE_GAINS if scheme == "rate" else CALIBRATED_FORCE_GAINS
    edge = gain_margin(linear_model(params=calibrated_parameters()), scheme, gains)
    ratios = {}
    for factor in (BELOW, ABOVE):
        result = run_scenario(_archive(archive), RunOptions(
            stop_time=stop, step=step, output=tmp_path / f"{factor}.csv", progress=False,
            variables=list(TWIST_COLUMNS),
            sets=gain_sets(scaled_gains(gains, factor * edge))))
        cols = read_csv(result.output)
        ratios[factor] = growth_ratio(np.asarray(cols["time"]), cols, window)
    assert ratios[BELOW] < 1.0 < ratios[ABOVE], ratios
