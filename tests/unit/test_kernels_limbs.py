"""The compiled limb kernel (fmus.common.limb_kernel) against the numpy reference
(fmus.common.kinematics) over random poses, and its Jacobian and rates against finite differences."""

import numpy as np
import pytest

from fmus.common import limb_kernel
from fmus.common.jit import AVAILABLE
from fmus.common.kinematics import Geometry, KinematicsError, inverse_kinematics, jacobian_H, limb_rates
from fmus.common.limb_kernel import LimbKernel
from fmus.common.parameters import REFERENCE

GEOM = Geometry.reference()
NOMINAL = np.array(REFERENCE.nominal_pose, dtype=float)
KERNEL = LimbKernel(GEOM)


def random_states(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    poses = NOMINAL + np.hstack([rng.uniform(-0.2, 0.2, (n, 3)), rng.uniform(-0.6, 0.6, (n, 3))])
    twists = np.hstack([rng.uniform(-1.0, 1.0, (n, 3)), rng.uniform(-3.0, 3.0, (n, 3))])
    return poses, twists


def test_kernel_is_compiled_when_numba_is_available():
    assert KERNEL.compiled == AVAILABLE


def test_lengths_and_jacobian_equal_the_reference_at_random_poses():
    poses, _ = random_states(300, seed=11)
    for pose in poses:
        L, H = KERNEL.lengths_and_jacobian(pose)
        np.testing.assert_allclose(L, inverse_kinematics(GEOM, pose).length, rtol=2e-16 * 4, atol=0)
        np.testing.assert_allclose(H, jacobian_H(GEOM, pose), rtol=0, atol=4e-16)


def test_raw_limbs_return_rotation_lever_arms_and_units():
    poses, _ = random_states(50, seed=12)
    p, q = GEOM.limb_layout
    R, rho, u, L = np.empty((3, 3)), np.empty((3, 6)), np.empty((3, 6)), np.empty(6)
    for pose in poses:
        assert limb_kernel.limbs(pose, p, q, 1e-9, 0.0, R, rho, u, L) == limb_kernel.OK
        kin = inverse_kinematics(GEOM, pose)
        np.testing.assert_allclose(R, kin.R_base_top, rtol=0, atol=2e-16 * 2)
        np.testing.assert_allclose(rho.T, kin.r_top_joint, rtol=0, atol=1e-15)
        np.testing.assert_allclose(u.T, kin.unit, rtol=0, atol=4e-16)


def test_rates_equal_the_reference_and_lengths_and_rates_agree():
    poses, twists = random_states(200, seed=13)
    p, q = GEOM.limb_layout
    out = np.empty(12)
    for pose, twist in zip(poses, twists, strict=True):
        assert limb_kernel.lengths_and_rates(np.concatenate([pose, twist]), p, q, 1e-9, 0.0, out) == 0
        np.testing.assert_allclose(out[:6], inverse_kinematics(GEOM, pose).length, rtol=1e-15, atol=0)
        np.testing.assert_allclose(out[6:], limb_rates(GEOM, pose, twist), rtol=0, atol=2e-15)


def test_jacobian_transpose_is_the_finite_difference_of_the_lengths():
    """Ldot = H^T twist: move the pose along the twist (position by v, attitude by exp(omega dt))
    and difference the kernel's lengths (central, step 1e-6)."""
    from scipy.spatial.transform import Rotation

    poses, twists = random_states(30, seed=14)
    dt = 1e-6
    for pose, twist in zip(poses, twists, strict=True):
        R = Rotation.from_euler("ZYX", pose[[5, 4, 3]])

        def moved(sign: float, pose=pose, twist=twist, R=R) -> np.ndarray:
            R_new = Rotation.from_rotvec(sign * dt * twist[3:]) * R
            gamma, beta, alpha = R_new.as_euler("ZYX")
            return np.r_[pose[:3] + sign * dt * twist[:3], alpha, beta, gamma]

        fd = (KERNEL.lengths_and_jacobian(moved(1.0))[0] - KERNEL.lengths_and_jacobian(moved(-1.0))[0])
        fd /= 2 * dt
        L_dot = KERNEL.jacobian(pose).T @ twist
        np.testing.assert_allclose(L_dot, fd, rtol=0, atol=1e-8)


def test_status_codes_and_errors():
    p, q = GEOM.limb_layout
    R, rho, u, L = np.empty((3, 3)), np.empty((3, 6)), np.empty((3, 6)), np.empty(6)
    bad = NOMINAL.copy()
    bad[0] = np.nan
    assert limb_kernel.limbs(bad, p, q, 1e-9, 0.0, R, rho, u, L) == limb_kernel.POSE_NOT_FINITE
    gimbal = NOMINAL + [0, 0, 0, 0, np.pi / 2, 0]
    assert limb_kernel.limbs(gimbal, p, q, 1e-9, 1e-6, R, rho, u, L) == limb_kernel.EULER_SINGULAR
    assert limb_kernel.limbs(NOMINAL, p, q, 10.0, 0.0, R, rho, u, L) == limb_kernel.LIMB_TOO_SHORT
    zero = NOMINAL.copy()
    zero[:3] = GEOM.p_base_joint[0] - GEOM.q_top_joint[0]
    with pytest.raises(KinematicsError, match="zero length"):
        KERNEL.lengths_and_jacobian(zero)


def test_layout_is_the_transposed_joints():
    p, q = GEOM.limb_layout
    assert np.array_equal(p.reshape(3, 6), GEOM.p_base_joint.T)
    assert np.array_equal(q.reshape(3, 6), GEOM.q_top_joint.T)
    assert GEOM.limb_layout is GEOM.limb_layout  # computed once per geometry
