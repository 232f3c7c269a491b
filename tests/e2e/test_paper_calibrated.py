"""The calibrated scenarios (paper_step_rate, paper_step_force) against the paper's two figures and the
numbers the README states: the joint set (calibrated on both figures) reaches each within 10 %, both
schemes sit on the stable rung of the paper's rule with the next rung unstable in the co-simulation,
and the linearised analysis puts the edge of stability where the co-simulation finds it. The
rate-only set (the documented `--set` values) reaches the rate figure but not the force figure."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from buildtools.build import scenario_path
from fmus.controllers.design.linear_analysis import gain_margin, linear_model, scaled_gains
from harness.errors import HarnessError
from harness.recorder import read_csv
from harness.run import RunOptions, run_scenario
from studies.calibration import PAPER_FORCE, PAPER_IMPROVEMENT, RUNS, TARGET, TOLERANCE
from studies.joint_calibration import overrides
from studies.paper_set import CALIBRATED_FORCE_GAINS, CALIBRATED_RATE_GAINS, calibrated_parameters
from studies.tuning import LADDER, TWIST_COLUMNS, gain_sets, growth_ratio

README = Path(__file__).resolve().parents[2] / "README.md"
#: the columns of the README's results table that hold the joint and the rate-only set's numbers
JOINT_COLUMN = "joint set, paper's rule"
RATE_ONLY_COLUMN = "rate-only set (c), paper's rule"
POSE_AND_TWIST = ["platform.x", "platform.y", "platform.z", "setpoint.*_d", *TWIST_COLUMNS]
ARCHIVES = {"rate": "paper_step_rate", "force": "paper_step_force"}


def readme_number(row_start: str, column: str = JOINT_COLUMN) -> float:
    """The first number in `column` of the README table row that starts with `row_start`."""
    lines = README.read_text().splitlines()
    header = next(line for line in lines if column in line and line.startswith("|"))
    col = [c.strip() for c in header.split("|")].index(column)
    row = next(line for line in lines if line.startswith(f"| {row_start}"))
    return float([c.strip() for c in row.split("|")][col].split()[0])


def _archive(name: str) -> Path:
    path = scenario_path(name)
    if not path.exists():
        pytest.skip(f"{path} not built: run `make build`")
    return path


def _run(scheme: str, out: Path, sets: list[str] = (), step: float | None = None) -> tuple[float, float]:
    """(2 % settling, growth ratio of the rule's stability check) of the paper archive of `scheme`
    over the rule's run (studies.calibration.RUNS); a run a component refuses is unstable."""
    _, stop, window = RUNS[scheme]
    try:
        result = run_scenario(_archive(ARCHIVES[scheme]), RunOptions(
            stop_time=stop, step=step, output=out, progress=False, variables=POSE_AND_TWIST, sets=list(sets)))
    except HarnessError:
        return math.nan, math.inf
    cols = read_csv(result.output)
    return result.metrics.step.settling_time, growth_ratio(np.asarray(cols["time"]), cols, window)


@pytest.fixture(scope="module")
def joint_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper_calibrated")
    return {s: _run(s, out / f"{s}.csv") for s in ARCHIVES}


def test_joint_set_reaches_both_figures_and_the_readme_numbers(joint_runs):
    rate, force = joint_runs["rate"][0], joint_runs["force"][0]
    assert abs(rate / TARGET - 1) <= TOLERANCE, rate  # the paper's 0.122 s
    assert abs(force / PAPER_FORCE - 1) <= TOLERANCE, force  # the paper's 0.058 s
    assert abs(100 * (1 - force / rate) - 100 * PAPER_IMPROVEMENT) <= 10.0  # 53 %, within 10 points
    assert rate == pytest.approx(readme_number('rate scheme, "final position obtained"'), abs=1.5e-3)
    assert force == pytest.approx(readme_number('force scheme, "final z-position reached"'), abs=1.5e-3)
    assert 100 * (1 - force / rate) == pytest.approx(readme_number("improvement"), abs=1.5)


@pytest.mark.parametrize("scheme", ["rate", "force"])
def test_the_rule_rung_is_stable_and_the_next_rung_is_not(joint_runs, tmp_path, scheme):
    """The paper's rule as studies/tuning.py defines it: at the archive's gains the platform's speed
    decays and z settles; one sqrt(2) rung higher it does not (grows, or does not settle)."""
    settling, growth = joint_runs[scheme]
    assert growth < 1.0 and math.isfinite(settling), (settling, growth)
    gains = CALIBRATED_RATE_GAINS if scheme == "rate" else CALIBRATED_FORCE_GAINS
    settling_up, growth_up = _run(scheme, tmp_path / "next.csv", gain_sets(scaled_gains(gains, LADDER)))
    assert growth_up >= 1.0 or not math.isfinite(settling_up), (settling_up, growth_up)


def test_rate_only_set_reaches_the_rate_figure_but_not_the_force_figure(tmp_path):
    """Calibrated on the rate figure alone (c), the force figure is a prediction: it misses the
    paper's 0.058 s by far more than the tolerance (README: the rate-only region's spread)."""
    rate, _ = _run("rate", tmp_path / "rate.csv", overrides("rate_only", "rate"))
    force, _ = _run("force", tmp_path / "force.csv", overrides("rate_only", "force"))
    assert abs(rate / TARGET - 1) <= TOLERANCE, rate
    assert abs(force / PAPER_FORCE - 1) > 2 * TOLERANCE, force
    readme_rate = readme_number('rate scheme, "final position obtained"', RATE_ONLY_COLUMN)
    readme_force = readme_number('force scheme, "final z-position reached"', RATE_ONLY_COLUMN)
    assert rate == pytest.approx(readme_rate, abs=1.5e-3)
    assert force == pytest.approx(readme_force, abs=1.5e-3)


#: gain factors relative to the linear edge of stability at which the co-simulation is checked
BELOW, ABOVE = 0.9, 1.1


# The force scheme runs at a quarter of its scenario step: the sampled force loop's one-step delay
# moves the co-simulated edge below the linear one at the archive's step (README).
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
