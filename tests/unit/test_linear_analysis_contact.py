"""Linear analysis with a contact, force-mode directions, the force loop's damping and the flow
feed-forward: against finite differences of the Environment model, the cylinder's own equations, the
continuous poles (h -> 0) and the free-floating rigid body."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from fmus.common.errors import ModelError
from fmus.controllers.design import linear_analysis as la
from fmus.controllers.design.gains import DEFAULT_FORCE_GAINS as G
from fmus.controllers.force_controller.force_control import ForceGains, spool_commands
from fmus.environment.contact import PlaneContact, contact_force

MODEL = la.linear_model()
Z_FORCE = np.array([False, False, True, False, False, False])
NORMAL = np.array([0.2, -0.1, -1.0]) / np.linalg.norm([0.2, -0.1, -1.0])
LEVER = np.array([0.05, -0.03, 0.1])


def test_plane_contact_linearisation_is_the_jacobian_of_the_environment_model():
    """-d wrench / d[pose; twist] of fmus.environment.contact (friction off, in contact, zero angles)
    by finite differences equals [K_c, C_c] (the rotation-vector and Euler-angle perturbations agree
    to first order at zero angles)."""
    k, c = 1e7, 2e4
    env = PlaneContact(point=(0.0, 0.0, 0.0), normal=tuple(NORMAL), stiffness=k, damping=c, friction=0.0,
                       v_slip=1e-3, tool=tuple(LEVER))
    lin = la.plane_contact_linearisation(k, c, NORMAL, LEVER)
    pose0 = np.concatenate([-LEVER - 1e-4 * NORMAL, np.zeros(3)])  # 0.1 mm in contact, at rest
    twist0 = np.zeros(6)

    def wrench(pose, twist):
        out = contact_force(env, pose, twist)
        return np.concatenate([out.force, out.moment])

    eps = 1e-8
    K_fd, C_fd = np.zeros((6, 6)), np.zeros((6, 6))
    for j in range(6):
        d = np.zeros(6)
        d[j] = eps
        K_fd[:, j] = -(wrench(pose0 + d, twist0) - wrench(pose0 - d, twist0)) / (2 * eps)
        C_fd[:, j] = -(wrench(pose0, twist0 + d) - wrench(pose0, twist0 - d)) / (2 * eps)
    # the moment's dependence on the lever arm times the preload is second order in the analysis
    np.testing.assert_allclose(lin.damping, C_fd, rtol=1e-6, atol=1e-6 * c)
    np.testing.assert_allclose(lin.stiffness[:3], K_fd[:3], rtol=1e-5, atol=1e-5 * k)
    assert np.allclose(lin.stiffness, lin.stiffness.T) and np.linalg.matrix_rank(lin.stiffness) == 1


def test_flow_feedforward_cancels_the_force_change_of_a_moving_limb():
    """The nonlinear cylinder of fmus.hydraulics at its equilibrium start (equal land drops): a limb
    extending at Ldot with xs = kv_flow Ldot changes its force 50x less than with the valve shut."""
    from fmus.hydraulics.actuator import ActuatorParams, equilibrium_pressures
    from fmus.hydraulics.cylinder import pressure_rates

    params = ActuatorParams()
    kv = la.flow_feedforward_gain(MODEL, F_hold=0.0)
    L = float(np.mean(MODEL.lengths))
    p1, p2 = equilibrium_pressures(0.0, params)

    def force_rate(xs: float, Ldot: float) -> float:
        """dF/dt caused by xs and Ldot (the cross-piston leakage's own drift at rest subtracted)."""
        rates = [pressure_rates(p1, p2, x, L, v, params.k) for x, v in ((xs, Ldot), (0.0, 0.0))]
        return params.A2 * (rates[0][1] - rates[1][1]) - params.A1 * (rates[0][0] - rates[1][0])

    kv_retract = la.flow_feedforward_gain(MODEL, F_hold=0.0, retract=True)
    for Ldot, gain in ((1e-4, kv), (-1e-4, kv_retract)):
        assert abs(force_rate(gain * Ldot, Ldot)) < 0.02 * abs(force_rate(0.0, Ldot))
    assert abs(force_rate(kv * -1e-4, -1e-4)) > 0.1 * abs(force_rate(0.0, -1e-4))  # one gain fits one way
    act = MODEL.actuator
    assert 0.85 < kv / (act.stiffness / act.force_rate_gain) < 0.95  # 12.4 MPa land drop against 10.35


def test_force_loop_damping_is_the_low_frequency_pole_of_the_free_floating_platform():
    """Force mode on x, y, z with Kv = 0 and no contact: the translations' slowest poles are those of
    M6 dv/dt = -H c_f H^T v (x, y: a few 1/s against the hydraulic modes' hundreds)."""
    gains = ForceGains(G.Kp, (0.0, 0.0, 0.0, *G.Kv[3:]), G.kf, G.xs_max)
    mode = np.array([True, True, True, False, False, False])
    poles = la.closed_loop_poles(MODEL, "force", gains, mode)
    C = la.force_loop_damping(MODEL)
    M = MODEL.M6[:3, :3]
    expected = -np.sort(np.linalg.eigvals(np.linalg.solve(M, C[:3, :3])).real)
    real = np.sort(poles.real[np.abs(poles.imag) < 1e-6])
    for e in expected[:2]:  # the two horizontal ones (the vertical one mixes with the oil modes)
        assert np.min(np.abs(real - e)) < 0.15 * abs(e)  # measured 8 %: the rotations couple in
    # the flow feed-forward at the linear model's own optimum (mid-pressure K_q) removes that damping
    act = MODEL.actuator
    fed = ForceGains(gains.Kp, gains.Kv, G.kf, G.xs_max, act.stiffness / act.force_rate_gain)
    real_fed = la.closed_loop_poles(MODEL, "force", fed, mode).real
    # without it: 3 free positions (poles at 0) and 3 damped velocities; with it: 6 near 0 (free floating)
    assert np.sum(np.abs(poles.real) < 1e-2) == 3 and np.sum(np.abs(real_fed) < 1e-2) == 6


def test_sampled_multipliers_tend_to_the_continuous_poles():
    """h -> 0: log(multiplier) / h -> the continuous closed-loop poles of the same contact."""
    lin = la.plane_contact_linearisation(1e7, 2e4, np.array([0.0, 0.0, -1.0]), np.array([0.0, 0.0, 0.1]))
    continuous = la.closed_loop_poles(MODEL, "force", G, Z_FORCE, lin)
    h = 1e-6
    sampled = np.log(la.sampled_contact_multipliers(MODEL, G, lin, h, Z_FORCE).astype(complex)) / h
    slow = continuous[np.argmax(continuous.real)]
    assert np.min(np.abs(sampled - slow)) < 0.01 * abs(slow)
    rho = la.contact_spectral_radius(MODEL, G, lin, h, Z_FORCE)
    assert math.log(rho) / h == pytest.approx(slow.real, rel=0.01)


def test_a_held_spring_pumps_energy_into_the_mass_it_holds():
    """The hold mechanism in isolation: x'' = -k x(t_k) / m held over h has the step map
    [[1 - (wh)^2/2, h], [-w^2 h, 1]] (exact), whose multipliers have |lambda|^2 = det = 1 + (wh)^2/2 > 1:
    without damping a sampled contact is unstable at any step; the contact's and the loop's damping
    must beat it (sampled_contact_multipliers builds the same map for the whole system)."""
    for wh in (0.05, 0.5, 1.9):
        aug = np.zeros((3, 3))
        aug[0, 1], aug[1, 2] = 1.0, 1.0  # h = 1, k/m = wh^2
        E = expm(aug)
        step = E[:2, :2] + E[:2, 2:] @ np.array([[-wh**2, 0.0]])
        np.testing.assert_allclose(step, [[1 - wh**2 / 2, 1.0], [-wh**2, 1.0]], atol=1e-12)
        np.testing.assert_allclose(np.abs(np.linalg.eigvals(step)), math.sqrt(1 + wh**2 / 2), rtol=1e-12)


def test_spool_commands_add_the_flow_feedforward_and_saturate():
    gains = ForceGains(G.Kp, G.Kv, 1e-7, 5e-4, kv_flow=1e-3, kv_flow_retract=2e-3)
    xs = spool_commands(gains, np.full(6, 100.0), np.zeros(6), np.array([0.1, -0.1, 0, 0, 0, 1.0]))
    np.testing.assert_allclose(xs, [1e-5 + 1e-4, 1e-5 - 2e-4, 1e-5, 1e-5, 1e-5, 5e-4])
    with pytest.raises(ModelError, match="kv_flow"):
        ForceGains(G.Kp, G.Kv, 1e-7, 5e-4, kv_flow=-1.0)
    with pytest.raises(ModelError, match="step"):
        la.sampled_contact_multipliers(MODEL, G, la.plane_contact_linearisation(1.0, 0.0, NORMAL, LEVER), 0.0)
