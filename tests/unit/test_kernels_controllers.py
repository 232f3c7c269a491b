"""Cheap controller building blocks (fmus.controllers.kernels) against scipy and the kinematics module."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fmus.common.errors import ModelError
from fmus.common.kinematics import Geometry, KinematicsError, inverse_kinematics, jacobian_H, rotation_matrix
from fmus.common.parameters import REFERENCE
from fmus.controllers import kernels

GEOM = Geometry.reference()
NOMINAL = np.array(REFERENCE.nominal_pose, dtype=float)


def scipy_error(euler, euler_d):
    return Rotation.from_matrix(rotation_matrix(*euler) @ rotation_matrix(*euler_d).T).as_rotvec()


@pytest.mark.parametrize("spread", [1e-4, 0.05, 0.5, 1.5])
def test_orientation_error_equals_scipy_rotvec(spread):
    rng = np.random.default_rng(7)
    for _ in range(500):
        euler_d = rng.uniform(-1.2, 1.2, 3)
        euler = euler_d + rng.uniform(-spread, spread, 3)
        np.testing.assert_allclose(kernels.orientation_error(euler, euler_d), scipy_error(euler, euler_d),
                                   rtol=0, atol=1e-14)


def test_orientation_error_near_a_half_turn_and_at_zero():
    for euler, euler_d in [((0.0, 0.0, np.pi - 1e-9), (0.0, 0.0, 0.0)), ((np.pi - 1e-7, 0.0, 0.0), (0, 0, 0)),
                           ((0.3, -0.2, 0.1), (0.3, -0.2, 0.1)), ((0.0, 1.2, 3.0), (0.1, -0.3, -0.1))]:
        got = kernels.orientation_error(np.array(euler), np.array(euler_d))
        want = scipy_error(np.array(euler), np.array(euler_d))
        # near pi the sign of the axis is arbitrary: compare the rotations they represent
        np.testing.assert_allclose(Rotation.from_rotvec(got).as_matrix(),
                                   Rotation.from_rotvec(want).as_matrix(), atol=1e-12)
        assert np.linalg.norm(got) == pytest.approx(np.linalg.norm(want), abs=1e-12)
    assert np.array_equal(kernels.orientation_error(np.zeros(3), np.zeros(3)), np.zeros(3))


def test_limbs_and_jacobian_equal_the_kinematics_module():
    limbs = kernels.LimbGeometry(GEOM)
    rng = np.random.default_rng(3)
    for _ in range(200):
        pose = NOMINAL + np.hstack([rng.uniform(-0.2, 0.2, 3), rng.uniform(-0.5, 0.5, 3)])
        L, H = limbs.limbs_and_jacobian(pose)
        np.testing.assert_allclose(L, inverse_kinematics(GEOM, pose).length, rtol=1e-15, atol=0)
        np.testing.assert_allclose(H, jacobian_H(GEOM, pose), rtol=0, atol=1e-15)


def test_zero_limb_is_refused():
    pose = NOMINAL.copy()
    pose[:3] = GEOM.p_base_joint[0] - GEOM.q_top_joint[0]
    with pytest.raises(KinematicsError, match="zero length"):
        kernels.LimbGeometry(GEOM).limbs_and_jacobian(pose)


def test_condition_number_equals_numpy_cond():
    H = jacobian_H(GEOM, NOMINAL + [0.01, 0.02, 0.0, 0.1, 0.0, 0.3])
    assert kernels.condition_number(H) == pytest.approx(np.linalg.cond(H), rel=1e-13)
    assert kernels.condition_number(np.zeros((6, 6))) == np.inf


@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning")
@pytest.mark.parametrize("bad", [[1.0] * 5, [np.nan] + [0.0] * 5, [np.inf] + [0.0] * 5,
                                 [1e308] * 5 + [np.nan]])
def test_finite6_refuses_bad_vectors(bad):
    with pytest.raises(ModelError, match="F_meas"):
        kernels.finite6("F_meas", bad, "force controller")


@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning")
def test_finite6_accepts_huge_finite_values():
    assert kernels.finite6("x", [1e308] * 6, "who").tolist() == [1e308] * 6
