"""Force control of the end effector, end to end on the built archives (issue 15): the contact
scenario presses with its commanded force while x and y hold; the reduced-gravity scenario follows the
ideal free-floating motion; a contact stiffness beyond the linear analysis' boundary makes the
co-simulation unstable, one inside it does not."""

from __future__ import annotations

import math

import numpy as np
import pytest

from buildtools.build import scenario_path
from fmus.controllers.design import linear_analysis as la
from fmus.controllers.force_controller.table import force_settings
from fmus.environment.table import plane_contact, push_schedule
from harness.run import RunOptions, run_scenario
from studies.scenario_values import read_system

CONTACT_VARIABLES = ["platform.x", "platform.y", "platform.z", "environment.normal_force",
                     "force_command.f_d_z", "setpoint.*_d"]


def _archive(name: str):
    archive = scenario_path(name)
    if not archive.exists():
        pytest.skip(f"{archive} not built: run `make build`")
    return archive


def _run(name: str, out, stop_time=None, sets=(), variables=CONTACT_VARIABLES,
         coupling: str = "auto") -> dict[str, np.ndarray]:
    result = run_scenario(_archive(name), RunOptions(stop_time=stop_time, output=out, progress=False,
                                                     variables=variables, sets=list(sets), coupling=coupling))
    data = np.genfromtxt(result.output, delimiter=",", names=True, deletechars="")
    return {n: data[n] for n in data.dtype.names}


@pytest.fixture(scope="module")
def contact(tmp_path_factory):
    return _run("contact_force", tmp_path_factory.mktemp("contact") / "contact_force.csv")


def test_contact_reaches_the_commanded_force_while_x_y_hold(contact):
    """Held 2 kN: the normal force is within 1 % of the command over the hold (0.3 .. 0.45 s), x and y
    stay within 5 um of their set point, and the release lets go (under 1 % of the press after 0.6 s:
    the monolithic reference keeps a light touch of 7.8 N to the end, which the default coupling
    reproduces; the hold lost the contact by 0.595 s)."""
    t, force, command = contact["time"], contact["environment.normal_force"], contact["force_command.f_d_z"]
    hold = (t >= 0.3) & (t <= 0.45)
    np.testing.assert_allclose(command[hold], 2000.0, rtol=1e-12)
    assert np.max(np.abs(force[hold] - 2000.0)) < 0.01 * 2000.0
    assert np.max(np.abs(contact["platform.x"])) < 5e-6 and np.max(np.abs(contact["platform.y"])) < 5e-6
    assert np.max(force[t >= 0.6]) < 0.01 * 2000.0
    assert np.max(force) < 1.5 * 2000.0  # the approach at ~1.6 cm/s does not slam into the surface


def test_the_rate_scheme_misses_the_force_when_the_stiffness_is_not_what_it_assumed(tmp_path):
    """contact_rate commands the surface + 2 kN / k: it gets close only when k is exactly the assumed
    1e7 N/m; with the surface 10x stiffer the same command presses far too hard."""
    variables = ["platform.z", "environment.normal_force", "setpoint.*_d"]
    assumed = _run("contact_rate", tmp_path / "assumed.csv", variables=variables)
    stiffer = _run("contact_rate", tmp_path / "stiffer.csv", variables=variables,
                   sets=["environment.stiffness=1e8"])
    end = assumed["time"] >= 1.4
    assert abs(np.mean(assumed["environment.normal_force"][end]) - 2000.0) < 0.1 * 2000.0
    assert np.mean(stiffer["environment.normal_force"][end]) > 3 * 2000.0


def _ideal_displacement(t: np.ndarray, push, mass: float) -> np.ndarray:
    """x(t) - x(0) of a free mass m under the push alone (trapezoidal rule on the exact pulse)."""
    fine = np.linspace(0.0, float(t[-1]), 200001)
    a = np.array([push.shape(s) for s in fine]) * push.magnitude / mass
    v = np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(fine))])
    x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(fine))])
    return np.interp(t, fine, x)


def test_reduced_gravity_follows_the_ideal_free_floating_response(tmp_path):
    """Zero g, a 300 N push of 0.05 s (60 % along x, 80 % along z): the horizontal motion follows the
    free payload's x = integral integral F_push / m within 15 % (the limbs add 10 % inertia); the
    vertical one moves the right way but is damped (the flow feed-forward would have to be exact to
    1 % on that axis: README Results)."""
    data = _run("reduced_gravity", tmp_path / "reduced_gravity.csv",
                variables=["platform.x", "platform.z", "setpoint.*_d"])
    system = read_system(scenario_path("reduced_gravity"))
    push = push_schedule(system.values["environment"])
    mass = float(system.values["platform"]["top_mass"])
    t = data["time"]
    ideal = _ideal_displacement(t, push, mass)
    after = t >= push.start + push.duration
    dx = data["platform.x"] - data["platform.x"][np.searchsorted(t, push.start)]
    dx_ideal = ideal * push.direction[0]
    ratio = dx[after] / dx_ideal[after]
    assert np.all((ratio > 0.85) & (ratio < 1.05)), (ratio.min(), ratio.max())
    dz = data["platform.z"][-1] - data["platform.z"][np.searchsorted(t, push.start)]
    assert 0.0 < dz < ideal[-1] * push.direction[2]


def test_reduced_gravity_rate_cannot_float_the_payload(tmp_path):
    """The same push on the position-controlled (rate) platform moves it by micrometres, not the
    centimetre of the free payload."""
    data = _run("reduced_gravity_rate", tmp_path / "rate.csv", variables=["platform.x", "setpoint.*_d"])
    assert np.max(np.abs(data["platform.x"])) < 1e-4


def _contact_model(stiffness: float):
    system = read_system(scenario_path("contact_force"))
    env = dict(system.values["environment"], stiffness=stiffness)
    c = plane_contact(env)
    gains, _, options = force_settings(system.values["controller"])
    lin = la.plane_contact_linearisation(c.stiffness, c.damping, np.array(c.normal), np.array(c.tool))
    return gains, np.array(options.force_mode), lin, system.step_size


@pytest.mark.parametrize(("stiffness", "stable"), [(1e9, True), (3e9, False)])
def test_stiffness_beyond_the_linear_boundary_is_unstable_in_co_simulation(tmp_path, stiffness, stable):
    """The sampled-data linear model (contact and controller held over h, the master's `zoh`) puts the
    boundary between 1e9 N/m (multiplier 0.9992: the contact oscillation decays at 7.6 1/s) and 3e9 N/m
    (1.016: grows).
    The co-simulation: at 1e9 the force oscillation after the impact decays at that rate (+-40 %); at
    3e9 it never settles and the tool keeps bouncing off the surface."""
    gains, force_mode, lin, h = _contact_model(stiffness)
    rho = la.contact_spectral_radius(la.linear_model(), gains, lin, h, force_mode)
    assert (rho < 1.0) == stable
    data = _run("contact_force", tmp_path / f"k{stiffness:.0e}.csv", stop_time=0.35,
                sets=[f"environment.stiffness={stiffness!r}"],
                variables=["environment.normal_force", "setpoint.*_d", "platform.z"],
                coupling="zoh")  # the hold the sampled-data model assumes
    t, force = data["time"], data["environment.normal_force"]
    windows = [(t > a) & (t <= a + 0.05) for a in (0.2, 0.25, 0.3)]
    ptp = [float(np.ptp(force[w])) for w in windows]
    if stable:
        decay = math.log(ptp[0] / ptp[2]) / 0.1
        assert decay == pytest.approx(-math.log(rho) / h, rel=0.4)
    else:
        assert min(ptp) > 2 * 2000.0
        assert np.mean(force[windows[2]] == 0.0) > 0.3  # the contact is lost most of the time
