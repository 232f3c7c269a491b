"""The paper's predictions, checked end to end on the built scenario archives (harness compare).

Nanua, "Discussion of Results": the force scheme settles faster than the rate scheme; the rate
scheme couples the z move into x and y; the force scheme without feed-forward sags below the target
by the weight over Kp_z; a feed-forward term removes that error; raising the rate scheme's gains any
further makes it unstable.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from buildtools.build import scenario_path
from fmus.common.geometry_table import geometry_from_values
from fmus.common.kinematics import jacobian_H
from fmus.controllers.force_controller.table import force_settings
from fmus.platform_dynamics.rigid_body import holding_forces
from fmus.platform_dynamics.table import rigid_body_parameters
from harness.errors import HarnessError
from harness.run import RunOptions, run_scenario
from studies.compare import compare
from studies.scenario_values import read_system

STEP = 0.002  # m: the paper's move, 140.0 -> 140.2 cm


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    archives = [scenario_path(name) for name in ("step_rate", "step_force", "step_force_ff")]
    missing = [a for a in archives if not a.exists()]
    if missing:
        pytest.skip(f"scenario archives not built ({missing[0]}): run `make build`")
    out = tmp_path_factory.mktemp("paper")
    return {r.name: r for r in compare(archives, out, interval=1e-3, progress=False)}


def test_force_scheme_settles_faster_than_the_rate_scheme(results):
    rate = results["step_rate"].metrics.step.settling_time
    force = results["step_force"].metrics.step.settling_time
    assert math.isfinite(rate) and math.isfinite(force)
    # the paper: 0.058 s / 0.122 s = 0.48; our ratio is reported in the README (Results)
    assert force / rate < 0.5


def test_rate_scheme_couples_the_z_move_into_x_and_y_more(results):
    rate = results["step_rate"].metrics.other_integral_deviation
    force = results["step_force"].metrics.other_integral_deviation
    for axis in ("x", "y"):
        assert rate[axis] > 2 * force[axis] > 0


def test_force_scheme_sags_by_the_weight_over_Kp_z(results):
    """Steady state without feed-forward: Kp e = the wrench that holds the load, so e_z = w_z / Kp_z."""
    system = read_system(scenario_path("step_force"))  # the parameters of the archive that ran
    platform = system.values["platform"]
    gains, _, _ = force_settings(system.values["controller"])
    geometry = geometry_from_values(platform)
    pose = np.array([platform[n] for n in ("x0", "y0", "z0", "alpha0", "beta0", "gamma0")])
    pose[2] += STEP
    wrench = jacobian_H(geometry, pose) @ holding_forces(geometry, rigid_body_parameters(platform), pose)
    predicted = wrench[2] / gains.Kp[2]
    measured = results["step_force"].metrics.step.steady_state_error
    assert measured == pytest.approx(predicted, rel=0.10)
    assert predicted > 0.05 * STEP  # a significant error, as the paper says


def test_gravity_feed_forward_removes_the_sag(results):
    sse = results["step_force_ff"].metrics.step.steady_state_error
    assert abs(sse) < 0.05 * STEP
    assert abs(sse) < 0.1 * abs(results["step_force"].metrics.step.steady_state_error)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_rate_scheme_goes_unstable_above_its_gain_margin(tmp_path, algorithm):
    """The linearised (continuous) analysis puts the rate loop's stability limit at kp_crit (README);
    above it the co-simulated platform diverges, below it stays bounded, with either algorithm at its
    default coupling (Jacobi with the hold calls the loop unstable already at 0.8 kp_crit)."""
    from fmus.controllers.design.gains import DEFAULT_RATE_GAINS
    from fmus.controllers.design.linear_analysis import rate_gain_margin

    archive = scenario_path("step_rate")
    if not archive.exists():
        pytest.skip(f"{archive} not built")
    factor = rate_gain_margin()
    assert 1.2 < factor < 20  # the tuned gain keeps a margin, and the margin is finite

    def growth(kp_factor: float) -> float:
        """Peak-to-peak x in [0.8, 0.9] s over that in [0.2, 0.3] s: > 1 for a growing oscillation."""
        options = RunOptions(stop_time=0.9, output=tmp_path / f"kp{kp_factor:.3g}.csv", progress=False,
                             algorithm=algorithm,
                             variables=["platform.x", "platform.z", "setpoint.*_d"], interval=1e-3,
                             sets=[f"controller.kp={DEFAULT_RATE_GAINS.kp * kp_factor!r}"])
        try:
            result = run_scenario(archive, options)
        except HarnessError:
            return math.inf  # a component refused a step: diverged out of its valid range
        data = np.genfromtxt(result.output, delimiter=",", names=True)
        t, x = data["time"], data["platformx"]
        late, early = (t > 0.8) & (t <= 0.9), (t > 0.2) & (t <= 0.3)
        return float(np.ptp(x[late]) / np.ptp(x[early]))

    assert growth(0.8 * factor) < 1.0
    assert growth(1.5 * factor) > 2.0
