"""Kinematics checked against independent formulations (scipy rotations, finite differences)."""

import dataclasses

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from fmus.common.errors import ModelError
from fmus.common.kinematics import (
    Geometry,
    KinematicsError,
    euler_rates_from_omega,
    forward_kinematics,
    inverse_kinematics,
    jacobian_H,
    omega_from_euler_rates,
    rotation_matrix,
)
from fmus.common.parameters import REFERENCE

GEOM = Geometry.reference()
NOMINAL = np.array(REFERENCE.nominal_pose)


def skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def random_poses(n: int, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return NOMINAL + np.hstack([rng.uniform(-0.15, 0.15, (n, 3)), rng.uniform(-0.2, 0.2, (n, 3))])


def test_rotation_matches_scipy_intrinsic_zyx():
    for alpha, beta, gamma in np.random.default_rng(0).uniform(-1.2, 1.2, (20, 3)):
        expected = Rotation.from_euler("ZYX", [gamma, beta, alpha]).as_matrix()
        np.testing.assert_allclose(rotation_matrix(alpha, beta, gamma), expected, atol=1e-14)


def test_euler_rates_match_finite_differences_of_rotation():
    rng = np.random.default_rng(2)
    for _ in range(10):
        euler = rng.uniform(-1.0, 1.0, 3)
        rates = rng.uniform(-2.0, 2.0, 3)
        dt = 1e-6
        R_plus = rotation_matrix(*(euler + dt * rates))
        R_minus = rotation_matrix(*(euler - dt * rates))
        W = (R_plus - R_minus) / (2 * dt) @ rotation_matrix(*euler).T
        omega_fd = np.array([W[2, 1], W[0, 2], W[1, 0]])
        np.testing.assert_allclose(omega_from_euler_rates(euler, rates), omega_fd, atol=1e-8)
        np.testing.assert_allclose(euler_rates_from_omega(euler, omega_fd), rates, atol=1e-7)


def test_euler_rates_singular_at_gimbal_lock():
    with pytest.raises(KinematicsError, match="singular"):
        euler_rates_from_omega(np.array([0.0, np.pi / 2, 0.0]), np.ones(3))


def test_nominal_limbs_are_inside_the_stroke_and_symmetric_without_payload_offset():
    kin = inverse_kinematics(GEOM, NOMINAL)
    cyl = REFERENCE.cylinder
    assert cyl.b2 + 0.2 < kin.length.min() and kin.length.max() < cyl.b1 + cyl.b2 - 0.2
    centred = Geometry.from_layout(dataclasses.replace(REFERENCE.joints, top_offset_x=0.0, top_offset_y=0.0))
    lengths = inverse_kinematics(centred, NOMINAL).length
    np.testing.assert_allclose(lengths, lengths[0], rtol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(kin.unit, axis=1), 1.0)


def test_H_transpose_matches_finite_differences_of_inverse_kinematics():
    rng = np.random.default_rng(3)
    for pose in random_poses(20):
        twist = rng.uniform(-1, 1, 6)
        R = rotation_matrix(*pose[3:])
        dt = 1e-6

        def lengths_after(tau: float, pose=pose, twist=twist, R=R) -> np.ndarray:
            # rigid motion with constant twist: p += v tau, R <- expm(skew(omega) tau) R
            R_new = expm(skew(twist[3:]) * tau) @ R
            euler = Rotation.from_matrix(R_new).as_euler("ZYX")[::-1]
            return inverse_kinematics(GEOM, np.r_[pose[:3] + twist[:3] * tau, euler]).length

        Ldot_fd = (lengths_after(dt) - lengths_after(-dt)) / (2 * dt)
        np.testing.assert_allclose(jacobian_H(GEOM, pose).T @ twist, Ldot_fd, rtol=1e-7, atol=1e-9)


def test_forward_kinematics_recovers_random_poses():
    for pose in random_poses(50, seed=4):
        lengths = inverse_kinematics(GEOM, pose).length
        recovered = forward_kinematics(GEOM, lengths, NOMINAL)
        np.testing.assert_allclose(recovered, pose, atol=1e-10)


def test_forward_kinematics_reports_non_convergence():
    lengths = inverse_kinematics(GEOM, NOMINAL).length * np.array([0.2, 3, 0.2, 3, 0.2, 3])
    with pytest.raises(KinematicsError):
        forward_kinematics(GEOM, lengths, NOMINAL, max_iter=20)


def test_statics_by_virtual_work():
    """The wrench H F does the same work as the limb forces on a virtual displacement."""
    rng = np.random.default_rng(5)
    for pose in random_poses(10, seed=6):
        F = rng.uniform(-5e3, 5e3, 6)
        wrench = jacobian_H(GEOM, pose) @ F
        # independent wrench: sum of limb forces along u_i and their moments about the CoM
        kin = inverse_kinematics(GEOM, pose)
        forces = F[:, None] * kin.unit
        np.testing.assert_allclose(wrench[:3], forces.sum(axis=0), rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(wrench[3:], np.cross(kin.r_top_joint, forces).sum(axis=0), atol=1e-9)
        # virtual work with finite-difference limb displacements (no H involved)
        delta = rng.uniform(-1, 1, 6) * 1e-7
        R_new = expm(skew(delta[3:])) @ kin.R_base_top
        euler = Rotation.from_matrix(R_new).as_euler("ZYX")[::-1]
        dL = inverse_kinematics(GEOM, np.r_[pose[:3] + delta[:3], euler]).length - kin.length
        assert F @ dL == pytest.approx(wrench @ delta, rel=1e-5)


def test_bad_geometry_is_reported():
    p = GEOM.p_base_joint.copy()
    p[1] = p[0]
    with pytest.raises(ModelError, match="coincide"):
        Geometry(p, GEOM.q_top_joint)
    with pytest.raises(ModelError, match="shape"):
        Geometry(np.zeros((5, 3)), GEOM.q_top_joint)
    line = np.column_stack([np.linspace(0, 1, 6), np.zeros(6), np.zeros(6)])
    with pytest.raises(ModelError, match="collinear"):
        Geometry(line, GEOM.q_top_joint)


@pytest.mark.parametrize(
    ("name", "value"),
    [("top_radius", -0.5), ("base_radius", 0.0), ("top_half_spread", 0.0), ("base_half_spread", 1.2)],
)
def test_bad_geometry_parameter_is_named(name, value):
    from fmus.common.geometry_table import GEOMETRY_VARIABLES, geometry_from_values

    values = {v.name: v.start for v in GEOMETRY_VARIABLES}
    values[name] = value
    with pytest.raises(ModelError, match=rf"parameter {name}\b"):
        geometry_from_values(values)
