"""Compact rigid-body model: conservation, statics, mass-matrix properties, analytic cases, errors."""

from dataclasses import replace

import numpy as np
import pytest

from fmus.common.errors import ModelError
from fmus.common.kinematics import (
    Geometry,
    euler_rates_from_omega,
    inverse_kinematics,
    jacobian_H,
    limb_rates,
    rotation_matrix,
)
from fmus.common.parameters import REFERENCE
from fmus.platform_dynamics.reference import newton_euler as ne
from fmus.platform_dynamics.rigid_body import (
    PlatformState,
    RigidBodyModel,
    RigidBodyParameters,
    accelerations,
    holding_forces,
    mass_matrix,
)

GEOM = Geometry.reference()
PARAMS = RigidBodyParameters.from_platform(REFERENCE)
NOMINAL = np.array(REFERENCE.nominal_pose)
MODEL = RigidBodyModel(GEOM, PARAMS)
#: the three-fold symmetric layout (payload centred), for the analytic special cases
CENTRED = Geometry.from_layout(replace(REFERENCE.joints, top_offset_x=0.0, top_offset_y=0.0))


def random_poses(n: int, seed: int, dx: float = 0.1, da: float = 0.1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return NOMINAL + np.hstack([rng.uniform(-dx, dx, (n, 3)), rng.uniform(-da, da, (n, 3))])


def energy(pose: np.ndarray, twist: np.ndarray) -> float:
    """Total energy of the 13 bodies from their own velocities (independent of the mass matrix)."""
    return sum(ne.total_energy(GEOM, PARAMS, pose, twist))


def pose_rate(pose: np.ndarray, twist: np.ndarray) -> np.ndarray:
    return np.concatenate([twist[:3], euler_rates_from_omega(pose[3:], twist[3:])])


# ------------------------------------------------------------------ conservation
def test_energy_is_conserved_in_free_flight():
    """F = 0, no damping: a 1 s ballistic flight (up 1.27 m and back; limbs 1.30..2.72 m, top
    spinning) conserves kinetic + potential energy of all 13 bodies to the integrator's accuracy."""
    y = np.concatenate([NOMINAL, [0.05, -0.03, 5.0, 0.3, -0.2, 0.5]])
    forces = np.zeros(6)
    kinetic0, potential0 = ne.total_energy(GEOM, PARAMS, y[:6], y[6:])
    e0 = kinetic0 + potential0
    dt = 1e-3
    drift = 0.0
    lengths = []
    for k in range(1, 1001):
        y = MODEL.rk4_step(y, forces, dt)
        lengths.append(MODEL.limb_lengths_and_rates(y[:6], y[6:])[0])
        if k % 50 == 0:
            drift = max(drift, abs(energy(y[:6], y[6:]) - e0))
    assert min(map(min, lengths)) > 1.2 and max(map(max, lengths)) < 2.8  # well inside, no singularity
    assert drift / kinetic0 < 1e-10, drift / kinetic0  # measured 3e-14


def test_energy_with_constant_forces_includes_their_potential():
    """Constant actuator forces are conservative with potential -sum F L: E - F.L is conserved."""
    forces = MODEL.holding_forces(NOMINAL) * 1.02
    y = np.concatenate([NOMINAL, [0.02, -0.01, 0.03, 0.05, -0.04, 0.08]])

    def total(y):
        return energy(y[:6], y[6:]) - forces @ inverse_kinematics(GEOM, y[:6]).length

    e0 = total(y)
    kinetic0 = ne.total_energy(GEOM, PARAMS, y[:6], y[6:])[0]
    for _ in range(200):
        y = MODEL.rk4_step(y, forces, 1e-3)
    assert abs(total(y) - e0) / kinetic0 < 1e-9


def test_power_balance_at_random_states():
    """dE/dt (finite differences along the model's own motion) = F . Ldot, the actuators' power."""
    rng = np.random.default_rng(21)
    for pose in random_poses(10, 22):
        twist = np.concatenate([rng.uniform(-0.5, 0.5, 3), rng.uniform(-1.0, 1.0, 3)])
        forces = rng.uniform(-5e3, 5e3, 6)
        acc = MODEL.accelerations(pose, twist, forces)
        eps = 1e-6
        rate = pose_rate(pose, twist)
        e_plus = energy(pose + eps * rate, twist + eps * acc)
        e_minus = energy(pose - eps * rate, twist - eps * acc)
        power = forces @ limb_rates(GEOM, pose, twist)
        assert (e_plus - e_minus) / (2 * eps) == pytest.approx(power, rel=1e-6, abs=1e-3)


def test_power_balance_with_an_external_wrench():
    """Virtual work of the external wrench: dE/dt = F . Ldot + f_ext . v + m_ext . omega."""
    rng = np.random.default_rng(23)
    for pose in random_poses(10, 24):
        twist = np.concatenate([rng.uniform(-0.5, 0.5, 3), rng.uniform(-1.0, 1.0, 3)])
        forces = rng.uniform(-5e3, 5e3, 6)
        wrench = np.concatenate([rng.uniform(-3e3, 3e3, 3), rng.uniform(-500.0, 500.0, 3)])
        acc = MODEL.accelerations(pose, twist, forces, wrench)
        eps = 1e-6
        rate = pose_rate(pose, twist)
        e_plus = energy(pose + eps * rate, twist + eps * acc)
        e_minus = energy(pose - eps * rate, twist - eps * acc)
        power = forces @ limb_rates(GEOM, pose, twist) + wrench @ twist
        assert (e_plus - e_minus) / (2 * eps) == pytest.approx(power, rel=1e-6, abs=1e-3)


@pytest.mark.parametrize("pose", [NOMINAL, *random_poses(3, 33, 0.15, 0.2)])
def test_external_wrench_is_held_by_the_virtual_work_forces(pose):
    """Statics by virtual work: H F + w_ext = grad V holds the platform still under a load w_ext."""
    wrench = np.array([300.0, -200.0, 2000.0, 50.0, -80.0, 30.0])
    forces = holding_forces(GEOM, PARAMS, pose) - np.linalg.solve(jacobian_H(GEOM, pose), wrench)
    assert np.max(np.abs(MODEL.accelerations(pose, np.zeros(6), forces, wrench))) < 1e-10
    assert np.max(np.abs(ne.accelerations(GEOM, PARAMS, pose, np.zeros(6), forces, wrench=wrench))) < 1e-9


def test_external_wrench_shape_is_checked():
    with pytest.raises(ModelError, match="external wrench"):
        MODEL.accelerations(NOMINAL, np.zeros(6), np.zeros(6), np.zeros(3))


# ------------------------------------------------------------------ statics
@pytest.mark.parametrize("pose", [NOMINAL, *random_poses(5, 31, 0.15, 0.2)])
def test_holding_forces_from_virtual_work_give_zero_accelerations(pose):
    """Virtual work: H F = grad V (V the potential energy of all 13 bodies, finite differences
    along unit twists). Those forces must equal holding_forces and give zero accelerations."""
    grad = np.zeros(6)
    eps = 1e-6
    for k in range(6):
        twist = np.zeros(6)
        twist[k] = 1.0
        rate = pose_rate(pose, twist)
        grad[k] = (ne.total_energy(GEOM, PARAMS, pose + eps * rate, np.zeros(6))[1]
                   - ne.total_energy(GEOM, PARAMS, pose - eps * rate, np.zeros(6))[1]) / (2 * eps)
    forces_vw = np.linalg.solve(jacobian_H(GEOM, pose), grad)
    forces = holding_forces(GEOM, PARAMS, pose)
    np.testing.assert_allclose(forces, forces_vw, rtol=1e-6)
    acc = MODEL.accelerations(pose, np.zeros(6), forces)
    assert np.max(np.abs(acc)) < 1e-10
    acc_brute = ne.accelerations(GEOM, PARAMS, pose, np.zeros(6), forces)
    assert np.max(np.abs(acc_brute)) < 1e-9


def test_holding_forces_with_massless_limbs_are_analytic():
    """Massless limbs at the symmetric nominal pose: each limb carries m g / (6 u_z)."""
    params = replace(PARAMS, m_lower=0.0, J_lower=0.0, m_upper=0.0, J_upper=0.0, J_upper_axial=0.0)
    u_z = inverse_kinematics(CENTRED, NOMINAL).unit[:, 2]
    expected = params.mass * params.gravity / (6 * u_z)
    np.testing.assert_allclose(holding_forces(CENTRED, params, NOMINAL), expected, rtol=1e-12)


def test_holding_forces_accept_platform_parameters():
    np.testing.assert_allclose(holding_forces(GEOM, REFERENCE, NOMINAL), MODEL.holding_forces(NOMINAL))


def test_limb_weight_raises_the_holding_force():
    params = replace(PARAMS, m_lower=0.0, J_lower=0.0, m_upper=0.0, J_upper=0.0, J_upper_axial=0.0)
    assert np.all(holding_forces(GEOM, PARAMS, NOMINAL) > holding_forces(GEOM, params, NOMINAL))


# ------------------------------------------------------------------ mass matrix
@pytest.mark.parametrize("pose", list(random_poses(20, 41, 0.2, 0.3)))
def test_mass_matrix_is_symmetric_positive_definite(pose):
    M = MODEL.mass_matrix(pose)
    assert np.max(np.abs(M - M.T)) < 1e-12 * np.max(np.abs(M))
    assert np.linalg.eigvalsh(M).min() > 0.0


@pytest.mark.parametrize("pose", [NOMINAL, *random_poses(4, 51)])
def test_mass_matrix_is_the_hessian_of_the_kinetic_energy(pose):
    """Body velocities are linear in the twist, so T = 1/2 twist^T M twist exactly: polarisation of
    the 13-body kinetic energy gives every entry of M independently of the compact algebra."""
    def kinetic(t):
        return ne.total_energy(GEOM, PARAMS, pose, t)[0]

    eye = np.eye(6)
    expected = np.zeros((6, 6))
    for i in range(6):
        for j in range(6):
            expected[i, j] = kinetic(eye[i] + eye[j]) - kinetic(eye[i]) - kinetic(eye[j]) if i != j \
                else 2.0 * kinetic(eye[i])
    np.testing.assert_allclose(mass_matrix(GEOM, PARAMS, pose), expected, rtol=1e-10, atol=1e-10)


def test_massless_limbs_leave_the_rigid_body_equations():
    """No limb inertia: M = blockdiag(m I, R J R^T) and Euler's law with its gyroscopic sign."""
    params = replace(PARAMS, m_lower=0.0, J_lower=0.0, m_upper=0.0, J_upper=0.0, J_upper_axial=0.0,
                     J_top=np.diag([20.0, 30.0, 45.0]))
    pose = NOMINAL + np.array([0.01, -0.02, 0.03, 0.05, -0.04, 0.1])
    twist = np.array([0.1, 0.2, -0.3, 0.7, -0.5, 0.9])
    forces = np.array([100.0, -200.0, 300.0, 50.0, 0.0, 400.0])
    R = rotation_matrix(*pose[3:])
    J = R @ params.J_top @ R.T
    w = twist[3:]
    wrench = jacobian_H(GEOM, pose) @ forces
    expected = np.concatenate([wrench[:3] / params.mass + [0, 0, -params.gravity],
                               np.linalg.solve(J, wrench[3:] - np.cross(w, J @ w))])
    np.testing.assert_allclose(accelerations(GEOM, params, pose, twist, forces), expected, rtol=1e-12)


def test_more_force_accelerates_upward_by_the_mass_matrix():
    """At rest, dF changes the acceleration by M^-1 H dF (linear in F)."""
    model = RigidBodyModel(CENTRED, PARAMS)
    forces = model.holding_forces(NOMINAL)
    acc = model.accelerations(NOMINAL, np.zeros(6), 1.1 * forces)
    expected = np.linalg.solve(model.mass_matrix(NOMINAL), jacobian_H(CENTRED, NOMINAL) @ (0.1 * forces))
    np.testing.assert_allclose(acc, expected, rtol=1e-10, atol=1e-12)
    assert acc[2] > 0.1 and np.all(np.abs(acc[[0, 1, 3, 4, 5]]) < 1e-9)


# ------------------------------------------------------------------ state and integration
def test_state_round_trip_and_derivative():
    state = PlatformState(NOMINAL, np.array([0.1, 0, 0, 0, 0, 0.2]))
    np.testing.assert_array_equal(PlatformState.from_array(state.to_array()).pose, state.pose)
    d = MODEL.derivative(state, np.zeros(6))
    np.testing.assert_allclose(d.pose[:3], state.twist[:3])
    np.testing.assert_allclose(d.pose[3:], euler_rates_from_omega(state.pose[3:], state.twist[3:]))
    np.testing.assert_allclose(MODEL.ode_rhs(state.to_array(), np.zeros(6)), d.to_array())


def test_rk4_is_fourth_order():
    """Halving the step cuts the error of a 0.1 s free motion by ~16."""
    y0 = np.concatenate([NOMINAL, [0.1, -0.2, 0.3, 0.5, -0.4, 0.6]])
    forces = MODEL.holding_forces(NOMINAL)

    def run(dt):
        y = y0.copy()
        for _ in range(int(round(0.1 / dt))):
            y = MODEL.rk4_step(y, forces, dt)
        return y

    ref = run(1e-4)
    e1 = np.linalg.norm(run(0.01) - ref)
    e2 = np.linalg.norm(run(0.005) - ref)
    assert 12 < e1 / e2 < 20


def test_limb_lengths_and_rates_match_kinematics():
    pose = random_poses(1, 61)[0]
    twist = np.array([0.1, -0.2, 0.3, 0.4, -0.5, 0.6])
    L, Ldot = MODEL.limb_lengths_and_rates(pose, twist)
    np.testing.assert_allclose(L, inverse_kinematics(GEOM, pose).length, rtol=1e-14)
    np.testing.assert_allclose(Ldot, limb_rates(GEOM, pose, twist), rtol=1e-12, atol=1e-15)


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    ("change", "word"),
    [
        ({"mass": 0.0}, "mass"),
        ({"m_upper": -1.0}, "m_upper"),
        ({"b_lower": float("nan")}, "b_lower"),
        ({"gravity": -9.81}, "gravity"),
        ({"J_top": np.diag([1.0, 1.0, 3.0])}, "triangle"),
        ({"J_top": np.diag([1.0, -1.0, 1.0])}, "positive definite"),
        ({"J_top": np.array([[1.0, 0.1, 0], [0, 1, 0], [0, 0, 1]])}, "symmetric"),
    ],
)
def test_bad_parameters_raise_model_error(change, word):
    fields = {k: getattr(PARAMS, k) for k in PARAMS.__dataclass_fields__}
    fields.update(change)
    with pytest.raises(ModelError, match=word):
        RigidBodyParameters(**fields)


def test_singular_poses_raise_model_error():
    with pytest.raises(ModelError, match="limb 1"):
        top_on_base_joint = NOMINAL.copy()
        top_on_base_joint[:3] = GEOM.p_base_joint[0] - GEOM.q_top_joint[0]
        MODEL.accelerations(top_on_base_joint, np.zeros(6), np.zeros(6))
    with pytest.raises(ModelError, match="beta"):
        MODEL.accelerations(NOMINAL + [0, 0, 0, 0, np.pi / 2, 0], np.zeros(6), np.zeros(6))
    with pytest.raises(ModelError, match="not finite"):
        MODEL.accelerations(NOMINAL + [np.nan, 0, 0, 0, 0, 0], np.zeros(6), np.zeros(6))
    with pytest.raises(ModelError, match="not finite"):
        MODEL.accelerations(NOMINAL, np.zeros(6), np.array([np.nan, 0, 0, 0, 0, 0]))


def test_holding_forces_refuse_a_singular_H():
    """Top member flat in the base plane at the base joints' height: H loses rank (no vertical
    force component in any limb)."""
    with pytest.raises(ModelError, match="singular"):
        holding_forces(GEOM, PARAMS, np.array([0.0, 0.0, -REFERENCE.joints.top_joint_height, 0, 0, 0]))
