"""Linear analysis: analytic special cases, an energy check of the mass matrix, the conserved
pressure level, hydraulic stiffness against hand formulas, and the H (in)dependence of eqs. (5)/(8)."""

import dataclasses

import numpy as np
import pytest

from fmus.common.errors import ModelError
from fmus.common.kinematics import Geometry, inverse_kinematics, jacobian_H, rotation_matrix
from fmus.common.parameters import REFERENCE
from fmus.controllers.design import gains as default_gains
from fmus.controllers.design.linear_analysis import (
    closed_loop_poles,
    conserved_pressure_levels,
    damping_ratios,
    full_state_matrix,
    gain_margin,
    limb_inclusive_mass_matrix,
    linear_model,
    place_rigid_body_poles,
    propose_force_gains,
    propose_rate_gains,
    restricted_poles,
    rigid_body_poles_force,
    rigid_body_poles_rate,
    slowest_pole,
)
from fmus.controllers.force_controller.force_control import ForceGains
from fmus.controllers.rate_controller.rate_control import RateGains

GEOM = Geometry.reference()
NOMINAL = np.array(REFERENCE.nominal_pose)
OTHER = NOMINAL + np.array([0.05, -0.08, 0.1, 0.1, -0.15, 0.3])


def assert_same_poles(actual, expected, rtol):
    """Every pole matched one-to-one with its nearest partner (order-free)."""
    actual, remaining = list(actual), list(expected)
    assert len(actual) == len(remaining)
    for p in actual:
        k = int(np.argmin(np.abs(np.array(remaining) - p)))
        assert abs(remaining[k] - p) <= rtol * abs(p) + 1e-12, (p, remaining[k])
        remaining.pop(k)


def _force_loop_through_the_limbs(M6, H, Kp, Kv):
    """Poles of the force scheme's rigid body written through the limbs at one pose: the task-space
    law w = -Kp q - Kv qd, the limb forces F = H^-1 w (eq. 10), the platform M6 qdd = H F."""
    n = len(M6)
    F_of_q, F_of_qd = np.linalg.solve(H, -np.diag(Kp)), np.linalg.solve(H, -np.diag(Kv))
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [np.linalg.solve(M6, H @ F_of_q), np.linalg.solve(M6, H @ F_of_qd)]])
    return np.linalg.eigvals(A)


def test_force_scheme_rigid_body_poles_do_not_depend_on_H_rate_scheme_poles_do():
    M6 = limb_inclusive_mass_matrix(GEOM, REFERENCE, NOMINAL)  # same M, J at both H
    H1, H2 = jacobian_H(GEOM, NOMINAL), jacobian_H(GEOM, OTHER)
    assert not np.allclose(H1, H2, atol=1e-2)
    Kp, Kv = place_rigid_body_poles(M6, 60.0, 0.7)
    # eq. (8): the limbs' H cancels, so the loop closed through the limbs at either pose has the
    # poles of M6 qdd + Kv qd + Kp q = 0
    eq8 = rigid_body_poles_force(M6, Kp, Kv)
    for H in (H1, H2):
        assert_same_poles(_force_loop_through_the_limbs(M6, H, Kp, Kv), eq8, rtol=1e-9)
    # a law that forgot H^-1 (F = w) would depend on the pose
    wrong = [np.linalg.eigvals(np.block([[np.zeros((6, 6)), np.eye(6)],
                                         [-np.linalg.solve(M6, H @ np.diag(Kp)),
                                          -np.linalg.solve(M6, H @ np.diag(Kv))]])) for H in (H1, H2)]
    assert np.max(np.abs(np.sort_complex(wrong[0]) - np.sort_complex(wrong[1]))) > 1.0
    # eq. (5): H K H^T changes with the pose, so do the poles
    r1, r2 = rigid_body_poles_rate(M6, H1, 1e6, 1e4), rigid_body_poles_rate(M6, H2, 1e6, 1e4)
    assert np.max(np.abs(np.sort_complex(r1) - np.sort_complex(r2))) > 1.0


def test_force_poles_of_a_diagonal_mass_matrix_are_placed_exactly():
    M6 = np.diag([250.0, 260.0, 270.0, 25.0, 26.0, 45.0])
    w = (30.0, 40.0, 50.0, 60.0, 70.0, 80.0)
    Kp, Kv = place_rigid_body_poles(M6, w, 0.6)
    poles = rigid_body_poles_force(M6, Kp, Kv)
    expected = np.concatenate([-0.6 * np.array(w) + 1j * s * 0.8 * np.array(w) for s in (1, -1)])
    assert_same_poles(poles, expected, rtol=1e-9)


def test_rate_poles_with_isotropic_mass_follow_the_singular_values_of_H():
    m = 300.0
    H = jacobian_H(GEOM, NOMINAL)
    kp, kv = 2e6, 3e4
    sigma2 = np.linalg.svd(H, compute_uv=False) ** 2
    # m s^2 + kv sigma^2 s + kp sigma^2 = 0 per singular direction
    expected = np.concatenate([np.roots([m, kv * s2, kp * s2]) for s2 in sigma2])
    poles = rigid_body_poles_rate(m * np.eye(6), H, kp, kv)
    assert_same_poles(poles, expected, rtol=1e-8)


def test_mass_matrix_gives_the_kinetic_energy_of_top_member_and_limbs():
    """Independent: body velocities from finite differences of the joint/limb geometry."""
    rng = np.random.default_rng(4)
    lb = REFERENCE.limb
    for pose in (NOMINAL, OTHER):
        M6 = limb_inclusive_mass_matrix(GEOM, REFERENCE, pose)
        np.testing.assert_allclose(M6, M6.T, atol=1e-12)
        twist = rng.uniform(-0.5, 0.5, 6)
        h = 1e-6

        def state(sign, pose=pose, twist=twist, h=h):
            from scipy.spatial.transform import Rotation

            R = Rotation.from_rotvec(sign * h * twist[3:]) * Rotation.from_euler("ZYX", pose[5:2:-1])
            g, b, a = R.as_euler("ZYX")
            return inverse_kinematics(GEOM, np.r_[pose[:3] + sign * h * twist[:3], a, b, g])

        kp_, km_, k0 = state(1), state(-1), inverse_kinematics(GEOM, pose)
        J_base = rotation_matrix(*pose[3:]) @ REFERENCE.top.inertia() @ rotation_matrix(*pose[3:]).T
        T = 0.5 * REFERENCE.top.mass * twist[:3] @ twist[:3] + 0.5 * twist[3:] @ J_base @ twist[3:]
        for i in range(6):
            u, l = k0.unit[i], k0.length[i]
            u_dot = (kp_.unit[i] - km_.unit[i]) / (2 * h)
            w_limb = np.cross(u, u_dot)  # swing angular velocity (no spin about its own axis)
            v_low = lb.b_lower * u_dot  # lower CoM: p_i + b_lower u
            v_up = (kp_.s_top_joint[i] - km_.s_top_joint[i]) / (2 * h) - lb.b_upper * u_dot  # s_i - b_upper u
            spin = u @ twist[3:]  # the rod spins with the top member about the limb axis
            T += 0.5 * lb.m_lower * v_low @ v_low + 0.5 * lb.J_lower * w_limb @ w_limb
            T += 0.5 * lb.m_upper * v_up @ v_up + 0.5 * lb.J_upper * w_limb @ w_limb
            T += 0.5 * lb.J_upper_axial * spin**2
            assert l > 0
        assert 0.5 * twist @ M6 @ twist == pytest.approx(T, rel=1e-7)


def test_mass_matrix_without_limb_masses_is_the_top_member():
    light = dataclasses.replace(
        REFERENCE,
        limb=dataclasses.replace(
            REFERENCE.limb, m_lower=0.0, m_upper=0.0, J_lower=0.0, J_upper=0.0, J_upper_axial=0.0
        ),
    )
    M6 = limb_inclusive_mass_matrix(GEOM, light, NOMINAL)
    np.testing.assert_allclose(M6, np.diag([250.0, 250, 250, 25, 25, 45]), atol=1e-12)


def test_pressure_level_is_conserved_and_only_adds_zero_poles():
    model = linear_model()
    for scheme, gains in (
        ("rate", default_gains.DEFAULT_RATE_GAINS),
        ("force", default_gains.DEFAULT_FORCE_GAINS),
    ):
        A = full_state_matrix(model, scheme, gains)
        C = conserved_pressure_levels(model, A.shape[0])
        assert np.max(np.abs(C @ A)) < 1e-12 * np.max(np.abs(C)) * np.max(np.abs(A))
        full = np.linalg.eigvals(A)
        assert np.sum(np.abs(full) < 1e-6) == 6
        assert_same_poles(full[np.abs(full) >= 1e-6], restricted_poles(A, C), rtol=1e-6)


def test_valves_closed_the_hydraulic_modes_are_the_oil_springs():
    """Zero gains, no damping, no leakage: the poles are +-j sqrt(eig(M^-1 H diag(k_h) H^T))."""
    stiff = dataclasses.replace(
        REFERENCE, cylinder=dataclasses.replace(REFERENCE.cylinder, damping=0.0, leakage=0.0)
    )
    model = linear_model(params=stiff)
    poles = closed_loop_poles(model, "rate", RateGains(0.0, 0.0))
    mech = poles[np.abs(poles.imag) < 2000]  # servovalve poles are at 942 rad/s, well separated below
    cyl = stiff.cylinder
    k_h = []
    for l in model.lengths:  # hand formula beta (A2^2/V2 + A1^2/V1), dead volumes included
        V2 = cyl.area_cap * (l - cyl.b2) + cyl.dead_volume_cap
        V1 = cyl.area_rod_side * (cyl.b1 + cyl.b2 - l) + cyl.dead_volume_rod
        k_h.append(cyl.bulk_modulus * (cyl.area_cap**2 / V2 + cyl.area_rod_side**2 / V1))
    K = model.H @ np.diag(k_h) @ model.H.T
    omega = np.sqrt(np.linalg.eigvals(np.linalg.solve(model.M6, K)).real)
    found = np.sort(np.abs(mech[np.abs(mech.real) < 1e-6 * np.abs(mech)].imag))
    expected = np.sort(np.concatenate([omega, omega]))
    np.testing.assert_allclose(found, expected, rtol=1e-8)


def test_rate_scheme_position_pole_matches_the_velocity_gain_at_low_gain():
    """Low kp, no leakage: each limb loop is Ldot = -K_v kp dL with the valve's velocity gain K_v
    (flow continuity of both chambers with the force and the pressure level held: hand derivation)."""
    tight = dataclasses.replace(REFERENCE, cylinder=dataclasses.replace(REFERENCE.cylinder, leakage=0.0))
    model = linear_model(params=tight)
    a = model.actuator
    kp = 1e-3
    poles = closed_loop_poles(model, "rate", RateGains(kp, 0.0))
    slow = np.sort(poles[np.abs(poles) < 1.0].real)
    # per limb: flow K_q xs fills V2 and drains V1; at low frequency the chambers are stiff and
    # Ldot = K_q xs (1/A2 ... ) solved from dF/dt ~ 0: (A2/V2 + A1/V1) K_q xs = (A2^2/V2 + A1^2/V1) Ldot
    K_v = a.servo_gain * a.K_q * (a.A2 / a.V2 + a.A1 / a.V1) / (a.A2**2 / a.V2 + a.A1**2 / a.V1)
    np.testing.assert_allclose(slow, -kp * K_v * np.ones(6), rtol=2e-2)


def test_default_gains_meet_their_design_criteria():
    model = linear_model()
    rate = closed_loop_poles(model, "rate", default_gains.DEFAULT_RATE_GAINS)
    assert rate.real.max() < 0
    # the tuned rate gains (proposal x RATE_TUNING_SCALE) keep the tuning's 6 dB gain margin
    assert gain_margin(model, "rate", default_gains.DEFAULT_RATE_GAINS) >= 2.0
    assert gain_margin(model, "force", default_gains.DEFAULT_FORCE_GAINS) >= 2.0
    force = closed_loop_poles(model, "force", default_gains.DEFAULT_FORCE_GAINS)
    assert force.real.max() < 0
    assert damping_ratios(np.array([slowest_pole(force)]))[0] >= default_gains.FORCE_ZETA
    assert damping_ratios(force).min() >= 0.95 * default_gains.FORCE_ZETA_MIN
    # the force scheme is much faster than the rate scheme (the paper's point)
    assert -slowest_pole(force).real > 10 * -slowest_pole(rate).real


def test_default_gains_are_the_rounded_proposals():
    model = linear_model()
    rate = propose_rate_gains(model, default_gains.RATE_ZETA, default_gains.RATE_ZETA_MIN)
    scale = default_gains.RATE_TUNING_SCALE
    assert rate.gains.kp * scale == pytest.approx(default_gains.DEFAULT_RATE_GAINS.kp, rel=5e-3)
    assert rate.gains.kv == pytest.approx(default_gains.DEFAULT_RATE_GAINS.kv, abs=1e-12)
    force = propose_force_gains(model, default_gains.FORCE_ZETA, default_gains.FORCE_ZETA_MIN)
    d = default_gains.DEFAULT_FORCE_GAINS
    assert default_gains.FORCE_TUNING_SCALE == 1.0  # the tuning kept the proposal
    np.testing.assert_allclose(force.gains.Kp, d.Kp, rtol=5e-3)
    np.testing.assert_allclose(force.gains.Kv, d.Kv, rtol=5e-3)
    assert force.gains.kf == pytest.approx(d.kf, rel=5e-3)


def test_force_scheme_is_unstable_with_the_wrong_force_loop_sign():
    """Sign check of the inner loop: xs = -kf (F_des - F) destabilises."""
    d = default_gains.DEFAULT_FORCE_GAINS
    model = linear_model()
    A = full_state_matrix(model, "force", ForceGains(d.Kp, d.Kv, d.kf))
    A_neg = A.copy()
    A_neg[24:, :24] *= -1.0  # flips the sign of the whole command to the valves
    assert np.linalg.eigvals(A_neg).real.max() > 0
    assert restricted_poles(A, conserved_pressure_levels(model, 30)).real.max() < 0


def test_bad_inputs_raise_model_errors():
    with pytest.raises(ModelError, match="mass_matrix"):
        linear_model(mass_matrix=np.ones((6, 6)) - 2 * np.eye(6))
    with pytest.raises(ModelError, match="scheme"):
        closed_loop_poles(linear_model(), "hybrid", default_gains.DEFAULT_RATE_GAINS)
    with pytest.raises(ModelError, match="outside the stroke"):
        linear_model(pose=NOMINAL + [0, 0, 0.6, 0, 0, 0])


def test_mass_matrix_matches_the_rigid_body_module_when_it_exists():
    """Two independent derivations: kinetic energy here, eq. (18) Newton-Euler in rigid_body."""
    rigid_body = pytest.importorskip("fmus.platform_dynamics.rigid_body")
    if not hasattr(rigid_body, "mass_matrix"):
        pytest.skip("rigid_body.mass_matrix not available yet")
    for pose in (NOMINAL, OTHER):
        np.testing.assert_allclose(
            limb_inclusive_mass_matrix(GEOM, REFERENCE, pose),
            rigid_body.mass_matrix(GEOM, REFERENCE, pose),
            rtol=1e-10,
            atol=1e-10,
        )
