"""Environment model against its analytic cases: static penetration, damping ratio, friction cone,
the wrench's power, the push pulse (fmus.environment.contact)."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fmus.common.errors import ModelError
from fmus.common.kinematics import rotation_matrix
from fmus.controllers.wrench_setpoint.table import command_profile, commanded_wrench
from fmus.environment.contact import PlaneContact, Push, contact_force, environment_wrench, trapezoid

CEILING = PlaneContact(point=(0.0, 0.0, 1.6), normal=(0.0, 0.0, -1.0), stiffness=1e7, damping=2e4,
                       friction=0.3, v_slip=1e-3, tool=(0.0, 0.0, 0.1))


def pose_at(z: float, angles=(0.0, 0.0, 0.0), xy=(0.0, 0.0)) -> np.ndarray:
    return np.array([*xy, z, *angles])


def test_no_force_out_of_contact():
    c = contact_force(CEILING, pose_at(1.49), np.array([0.0, 0.0, 0.3, 0.0, 0.0, 0.0]))
    assert c.penetration == pytest.approx(-0.01)
    assert c.normal_force == 0.0 and not np.any(c.force) and not np.any(c.moment)


@pytest.mark.parametrize("load", [100.0, 2000.0, 5e4])
@pytest.mark.parametrize("k", [1e5, 1e7, 1e9])
def test_static_penetration_is_load_over_stiffness(load, k):
    """At rest the normal force is k delta: the top member pressing with F sits F/k into the surface."""
    contact = replace(CEILING, stiffness=k)
    delta = load / k
    c = contact_force(contact, pose_at(1.5 + delta), np.zeros(6))
    assert c.penetration == pytest.approx(delta, rel=1e-9)
    np.testing.assert_allclose(c.force, [0.0, 0.0, -load], rtol=1e-9, atol=1e-9)  # pushes the top down


def test_normal_points_out_of_the_environment_for_any_plane():
    """A tilted wall: the force is along its normal and the penetration is measured along it."""
    n = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    contact = replace(CEILING, normal=tuple(n), point=(0.3, 0.1, 1.2), tool=(0.0, 0.0, 0.0), friction=0.0)
    depth = 2e-4
    pose = np.concatenate([np.array([0.3, 0.1, 1.2]) - depth * n, np.zeros(3)])
    c = contact_force(contact, pose, np.zeros(6))
    assert c.penetration == pytest.approx(depth)
    np.testing.assert_allclose(c.force, contact.stiffness * depth * n, rtol=1e-9)


@pytest.mark.parametrize("zeta", [0.05, 0.2, 0.5])
def test_damping_ratio_of_a_mass_on_the_contact(zeta):
    """A mass m pressed by F onto the contact: oscillation at sqrt(k/m), log decrement of zeta =
    c / (2 sqrt(k m)), settling at F/k."""
    m, k, load = 250.0, 1e7, 3000.0
    contact = replace(CEILING, stiffness=k, damping=2.0 * zeta * math.sqrt(k * m), friction=0.0)
    assert contact.damping_ratio(m) == pytest.approx(zeta)
    surface = 1.5  # CoM height at first touch

    def rhs(t, y):
        f = contact_force(contact, pose_at(y[0]), np.array([0.0, 0.0, y[1], 0.0, 0.0, 0.0])).force[2]
        return [y[1], (load + f) / m]  # the load pushes up into the ceiling

    wn = math.sqrt(k / m)
    t_end = 3.0 * 2 * math.pi / wn
    sol = solve_ivp(rhs, (0.0, t_end), [surface, 0.0], method="DOP853", rtol=1e-11, atol=1e-14,
                    dense_output=True)
    t = np.linspace(0.0, t_end, 30001)
    x = sol.sol(t)[0] - surface - load / k  # deviation from the static penetration
    peaks = [i for i in range(1, len(x) - 1) if x[i] > x[i - 1] and x[i] >= x[i + 1] and x[i] > 0]
    assert len(peaks) >= 2
    decrement = math.log(x[peaks[0]] / x[peaks[1]])
    measured = decrement / math.sqrt(4 * math.pi**2 + decrement**2)
    assert measured == pytest.approx(zeta, rel=1e-3)
    period = t[peaks[1]] - t[peaks[0]]
    assert period == pytest.approx(2 * math.pi / (wn * math.sqrt(1 - zeta**2)), rel=1e-3)
    if zeta >= 0.5:
        assert sol.sol(t_end)[0] - surface == pytest.approx(load / k, rel=1e-3)


def test_friction_stays_in_the_cone_and_opposes_the_slip():
    rng = np.random.default_rng(5)
    for _ in range(200):
        angles = rng.uniform(-0.2, 0.2, 3)
        twist = np.concatenate([rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.5, 0.5, 3)])
        c = contact_force(CEILING, pose_at(1.5002, angles), twist)
        tangential = c.force - (c.force @ np.array(CEILING.normal)) * np.array(CEILING.normal)
        np.testing.assert_allclose(tangential, c.friction, atol=1e-9)
        assert abs(c.friction @ np.array(CEILING.normal)) < 1e-9
        if c.normal_force > 0:
            assert np.linalg.norm(c.friction) < CEILING.friction * c.normal_force
            if np.linalg.norm(c.slip) > 1e-9:
                assert c.friction @ c.slip < 0.0


@pytest.mark.parametrize(("slip", "fraction"), [(1e-3, 1 / math.sqrt(2)), (1e-1, 0.99995), (1e-6, 1e-3)])
def test_regularised_coulomb_friction_reaches_mu_normal(slip, fraction):
    """|F_t| = mu F_n |v_t| / sqrt(|v_t|^2 + v_slip^2) on a pure slide at rest penetration."""
    contact = replace(CEILING, damping=0.0)
    c = contact_force(contact, pose_at(1.5001), np.array([slip, 0.0, 0.0, 0.0, 0.0, 0.0]))
    assert c.normal_force == pytest.approx(1e3)
    assert np.linalg.norm(c.friction) == pytest.approx(fraction * 0.3 * 1e3, rel=1e-4)
    assert c.friction[0] < 0.0


def test_wrench_power_equals_the_tool_point_power():
    """[F; r x F] is the wrench at the CoM of a force F at the tool point: f.v + m.omega = F.sdot."""
    rng = np.random.default_rng(6)
    contact = replace(CEILING, tool=(0.2, -0.1, 0.1))
    for _ in range(50):
        angles = rng.uniform(-0.1, 0.1, 3)
        pose = pose_at(1.5 + rng.uniform(0, 5e-4) - 0.1 * (1 - math.cos(angles[0]) * math.cos(angles[1])),
                       angles, rng.uniform(-0.05, 0.05, 2))
        twist = np.concatenate([rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.5, 0.5, 3)])
        c = contact_force(contact, pose, twist)
        r = rotation_matrix(*angles) @ np.array(contact.tool)
        sdot = twist[:3] + np.cross(twist[3:], r)
        power = c.force @ twist[:3] + c.moment @ twist[3:]
        assert power == pytest.approx(c.force @ sdot, rel=1e-12, abs=1e-9)


def test_push_pulse_and_its_impulse():
    push = Push(500.0, (0.0, 3.0, 4.0), start=0.1, duration=0.05, rise=0.01)
    np.testing.assert_allclose(push.direction, [0.0, 0.6, 0.8])
    assert push.shape(0.1) == 0.0 and push.shape(0.105) == pytest.approx(0.5) and push.shape(0.13) == 1.0
    assert push.shape(0.145) == pytest.approx(0.5) and push.shape(0.15) == pytest.approx(0.0, abs=1e-12)
    t = np.linspace(0.0, 0.3, 300001)
    impulse = np.trapezoid([push.shape(s) for s in t], t) * push.magnitude
    assert impulse == pytest.approx(push.impulse, rel=1e-6)
    assert push.impulse == pytest.approx(500.0 * 0.04)
    env = environment_wrench(CEILING, push, 0.12, pose_at(1.4), np.zeros(6))
    np.testing.assert_allclose(env.wrench, [0.0, 300.0, 400.0, 0.0, 0.0, 0.0])


def test_rectangular_pulse_and_command_profile():
    assert trapezoid(0.0, 0.0, 1.0, 0.0) == 0.0 and trapezoid(0.5, 0.0, 1.0, 0.0) == 1.0
    values = {"f_d_x_hold": 0.0, "f_d_y_hold": 0.0, "f_d_z_hold": 2000.0, "m_d_alpha_hold": 0.0,
              "m_d_beta_hold": 0.0, "m_d_gamma_hold": 10.0, "t_start": 0.1, "duration": 0.3, "ramp": 0.1}
    hold, timing = command_profile(values)
    np.testing.assert_allclose(commanded_wrench(hold, timing, 0.15), [0, 0, 1000.0, 0, 0, 5.0])
    np.testing.assert_allclose(commanded_wrench(hold, timing, 0.3), hold)
    with pytest.raises(ModelError, match="ramp"):
        command_profile({**values, "ramp": 0.2})


@pytest.mark.parametrize(("change", "word"), [
    ({"stiffness": -1.0}, "stiffness"), ({"damping": float("nan")}, "damping"), ({"v_slip": 0.0}, "v_slip"),
    ({"normal": (0.0, 0.0, 0.0)}, "normal_x"), ({"friction": -0.1}, "friction"),
])
def test_bad_contact_parameters_name_the_parameter(change, word):
    with pytest.raises(ModelError, match=word):
        replace(CEILING, **change)


def test_bad_push_and_state_are_refused():
    with pytest.raises(ModelError, match="push_rise"):
        Push(1.0, (0.0, 0.0, 1.0), 0.0, 0.1, 0.06)
    with pytest.raises(ModelError, match="push_x"):
        Push(1.0, (0.0, 0.0, 0.0), 0.0, 0.1, 0.0)
    with pytest.raises(ModelError, match="not finite"):
        contact_force(CEILING, np.array([0, 0, np.nan, 0, 0, 0]), np.zeros(6))
