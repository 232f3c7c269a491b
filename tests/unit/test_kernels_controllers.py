"""The compiled controller laws and Setpoint against their readable numpy/scipy references (written
here, from the equations of the modules' docstrings) over random inputs, to rounding."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fmus.common import linear6
from fmus.common.errors import ModelError
from fmus.common.kinematics import (
    Geometry,
    inverse_kinematics,
    jacobian_H,
    omega_from_euler_rates,
    rotation_matrix,
)
from fmus.common.parameters import REFERENCE
from fmus.controllers.force_controller.force_control import (
    ConditionLimits,
    ForceControlLaw,
    ForceControlOptions,
    ForceGains,
    condition_number,
    force_control,
    limb_forces,
    orientation_error,
)
from fmus.controllers.rate_controller.rate_control import RateControlLaw, RateGains, rate_law
from fmus.controllers.setpoint.setpoint import (
    SINE,
    SMOOTH,
    STEP,
    SetpointParameters,
    pose_and_rates,
    setpoint,
)

GEOM = Geometry.reference()
NOMINAL = np.array(REFERENCE.nominal_pose, dtype=float)
LIMITS = ConditionLimits()


def close(a, b, rel: float) -> bool:
    """Agreement relative to the vector's size."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b))) <= rel * max(1.0, float(np.max(np.abs(b))))


def random_pose(rng, spread: float = 1.0) -> np.ndarray:
    return NOMINAL + spread * np.concatenate([rng.uniform(-0.15, 0.15, 3), rng.uniform(-0.4, 0.4, 3)])


# ------------------------------------------------------------------ references
def scipy_error(euler, euler_d):
    return Rotation.from_matrix(rotation_matrix(*euler) @ rotation_matrix(*euler_d).T).as_rotvec()


def reference_force_law(gains, pose_d, twist_d, pose, twist, F_meas, w_ff, mode, wrench_d, Ldot):
    """Eqs. (6), (10), (11): numpy, scipy's log map, LAPACK's solve and SVD."""
    e = np.r_[pose[:3] - pose_d[:3], scipy_error(pose[3:], pose_d[3:])]
    stiffness = np.where(mode, wrench_d, -np.array(gains.Kp) * e)
    w = stiffness - np.array(gains.Kv) * (twist - twist_d) + w_ff
    H = jacobian_H(GEOM, pose)
    F = np.linalg.solve(H, w)
    xs = gains.kf * (F - F_meas) + np.where(Ldot > 0, gains.kv_flow, gains.kv_flow_retract) * Ldot
    return np.clip(xs, -gains.xs_max, gains.xs_max), F, w, np.linalg.cond(H)


def reference_rate_law(gains, pose_d, twist_d, L, Ldot):
    """Eq. (9) with inverse kinematics and Ldot_d = H^T twist_d."""
    L_d = inverse_kinematics(GEOM, pose_d).length
    Ldot_d = jacobian_H(GEOM, pose_d).T @ twist_d
    i = np.clip(-gains.kp * (L - L_d) - gains.kv * (Ldot - Ldot_d), -gains.rated_current, gains.rated_current)
    return i, L_d, Ldot_d


def reference_setpoint(params, t):
    pose, rates = pose_and_rates(params, t)
    return pose, np.concatenate([rates[:3], omega_from_euler_rates(pose[3:], rates[3:])])


# ------------------------------------------------------------------ pieces
@pytest.mark.parametrize("spread", [1e-4, 0.05, 0.5, 1.5])
def test_orientation_error_equals_scipy_rotvec(spread):
    rng = np.random.default_rng(7)
    for _ in range(500):
        euler_d = rng.uniform(-1.2, 1.2, 3)
        euler = euler_d + rng.uniform(-spread, spread, 3)
        np.testing.assert_allclose(orientation_error(euler, euler_d), scipy_error(euler, euler_d),
                                   rtol=0, atol=1e-14)


def test_orientation_error_near_a_half_turn_and_at_zero():
    for euler, euler_d in [((0.0, 0.0, np.pi - 1e-9), (0.0, 0.0, 0.0)), ((np.pi - 1e-7, 0.0, 0.0), (0, 0, 0)),
                           ((0.3, -0.2, 0.1), (0.3, -0.2, 0.1)), ((0.0, 1.2, 3.0), (0.1, -0.3, -0.1))]:
        got = orientation_error(np.array(euler), np.array(euler_d))
        want = scipy_error(np.array(euler), np.array(euler_d))
        # near pi the sign of the axis is arbitrary: compare the rotations they represent
        np.testing.assert_allclose(Rotation.from_rotvec(got).as_matrix(),
                                   Rotation.from_rotvec(want).as_matrix(), atol=1e-12)
        assert np.linalg.norm(got) == pytest.approx(np.linalg.norm(want), abs=1e-12)
    assert np.array_equal(orientation_error(np.zeros(3), np.zeros(3)), np.zeros(3))


def test_condition_number_equals_numpy_cond_over_random_matrices():
    rng = np.random.default_rng(4)
    for _ in range(200):
        H = jacobian_H(GEOM, random_pose(rng, 2.0))
        assert condition_number(H) == pytest.approx(np.linalg.cond(H), rel=1e-13)
    for scale in (1e-3, 1e-8):  # graded singular values: Jacobi keeps the small one accurate
        U, _ = np.linalg.qr(rng.normal(size=(6, 6)))
        V, _ = np.linalg.qr(rng.normal(size=(6, 6)))
        H = U @ np.diag([3.0, 2.0, 1.5, 1.0, 0.5, scale]) @ V.T
        assert condition_number(H) == pytest.approx(3.0 / scale, rel=1e-7)
    assert condition_number(np.zeros((6, 6))) == math.inf


@pytest.mark.parametrize("solve", [linear6.solve6_entry, linear6.solve6], ids=["entry", "python"])
def test_the_6x6_solver_pivots_and_equals_lapack(solve):
    """`fmus.common.linear6.solve6` (compiled entry, and the plain Python source) against LAPACK, on
    general and on symmetric positive definite matrices (the mass matrix)."""
    rng = np.random.default_rng(5)
    x = np.empty(6)
    for k in range(200):
        A = rng.normal(size=(6, 6))
        if k % 2:
            A = A @ A.T + 0.1 * np.eye(6)
        else:
            A[0, 0] = 0.0  # needs a row swap
        b = rng.normal(size=6) * 1e3
        A_before, b_before = A.copy(), b.copy()
        assert solve(A, b, x)
        assert np.array_equal(A, A_before) and np.array_equal(b, b_before)
        assert close(x, np.linalg.solve(A, b), 1e-11 * np.linalg.cond(A))
    assert not solve(np.zeros((6, 6)), np.ones(6), x)


# ------------------------------------------------------------------ whole laws
@pytest.mark.parametrize("flow", [False, True])
def test_force_law_kernel_equals_the_reference_over_random_inputs(flow):
    rng = np.random.default_rng(21 + flow)
    gains = ForceGains(Kp=tuple(rng.uniform(1e5, 1e7, 6)), Kv=tuple(rng.uniform(1e3, 1e5, 6)), kf=2e-7,
                       xs_max=5e-4, kv_flow=0.01 * flow, kv_flow_retract=0.02 * flow)
    for _ in range(300):
        pose, pose_d = random_pose(rng), random_pose(rng, 0.1)
        twist, twist_d = rng.uniform(-0.5, 0.5, 6), rng.uniform(-0.5, 0.5, 6)
        F_meas, w_ff = rng.uniform(-5e3, 5e3, 6), rng.uniform(-3e3, 3e3, 6)
        mode, wrench_d = rng.uniform(size=6) < 0.3, rng.uniform(-500, 500, 6)
        Ldot = rng.uniform(-0.1, 0.1, 6)
        out = force_control(GEOM, gains, LIMITS, pose_d, twist_d, pose, twist, F_meas, w_ff, mode, wrench_d,
                            Ldot)
        xs, F, w, cond = reference_force_law(gains, pose_d, twist_d, pose, twist, F_meas, w_ff, mode,
                                             wrench_d, Ldot if flow else np.zeros(6))
        assert close(out.wrench, w, 1e-14)
        assert close(out.F_des, F, 1e-13)
        assert close(out.xs, xs, 1e-13)
        assert out.cond_H == pytest.approx(cond, rel=1e-13)


def test_force_law_object_equals_the_free_function_and_owns_its_constants():
    rng = np.random.default_rng(8)
    gains = ForceGains(Kp=(1e6,) * 6, Kv=(1e4,) * 6, kf=1e-7)
    law = ForceControlLaw(GEOM, gains, LIMITS, ForceControlOptions(), NOMINAL)
    other = ForceControlLaw(Geometry.from_layout(REFERENCE.joints), gains, LIMITS, ForceControlOptions(),
                            NOMINAL)
    assert law.model is not other.model and np.array_equal(law.model, other.model)
    for _ in range(50):
        pose, pose_d = random_pose(rng), random_pose(rng, 0.1)
        twist, F = rng.uniform(-0.5, 0.5, 6), rng.uniform(-5e3, 5e3, 6)
        got = law.evaluate(0.0, pose_d, np.zeros(6), pose, twist, F)
        want = force_control(GEOM, gains, LIMITS, pose_d, np.zeros(6), pose, twist, F, np.zeros(6))
        assert np.array_equal(got.xs, want.xs) and np.array_equal(got.F_des, want.F_des)


@pytest.mark.parametrize("name", ["pose", "twist", "pose_d", "twist_d", "F_meas"])
def test_force_law_names_a_non_finite_input(name):
    args = {"pose_d": NOMINAL, "twist_d": np.zeros(6), "pose": NOMINAL, "twist": np.zeros(6),
            "F_meas": np.zeros(6)}
    args[name] = np.r_[np.nan, np.zeros(5)]
    with pytest.raises(ModelError, match=f"force controller: {name} needs six finite values"):
        force_control(GEOM, ForceGains(Kp=(1.0,) * 6, Kv=(1.0,) * 6, kf=1e-7), LIMITS, **args)
    with pytest.raises(ModelError, match=f"{name} needs six"):
        args[name] = np.zeros(5)
        force_control(GEOM, ForceGains(Kp=(1.0,) * 6, Kv=(1.0,) * 6, kf=1e-7), LIMITS, **args)


def test_limb_forces_refuse_a_singular_H():
    with pytest.raises(ModelError, match="badly conditioned"):
        limb_forces(np.ones((6, 6)), np.ones(6), LIMITS)


def test_rate_law_kernel_equals_the_reference_over_random_inputs():
    rng = np.random.default_rng(31)
    gains = RateGains(kp=0.5, kv=0.02, rated_current=0.015)
    law = RateControlLaw(GEOM, gains)
    for _ in range(300):
        pose_d, twist_d = random_pose(rng), rng.uniform(-0.5, 0.5, 6)
        L, Ldot = rng.uniform(1.2, 1.8, 6), rng.uniform(-0.2, 0.2, 6)
        want = reference_rate_law(gains, pose_d, twist_d, L, Ldot)
        for got in (law.evaluate(pose_d, twist_d, L, Ldot), rate_law(GEOM, gains, pose_d, twist_d, L, Ldot)):
            assert close(got[0], want[0], 1e-15)
            np.testing.assert_allclose(got[1], want[1], rtol=1e-15, atol=0)
            assert close(got[2], want[2], 1e-15)


@pytest.mark.parametrize("profile", [STEP, SMOOTH, SINE])
def test_setpoint_kernel_equals_the_reference_over_random_times(profile):
    rng = np.random.default_rng(41 + profile)
    params = SetpointParameters(
        profile=profile, pose_0=tuple(random_pose(rng, 0.5)), pose_1=tuple(random_pose(rng, 0.5)),
        t_start=0.1, duration=0.2, amplitude=tuple(rng.uniform(0, 0.1, 6)),
        frequency=tuple(rng.uniform(0, 3, 6)), phase=tuple(rng.uniform(-1, 1, 6)),
    )
    times = np.r_[rng.uniform(-0.1, 0.5, 300), 0.1, 0.1 - 1e-10, 0.3, 0.3 - 1e-10, 0.09 + 0.01]
    for t in times:
        pose, twist = setpoint(params, float(t))
        want_pose, want_twist = reference_setpoint(params, float(t))
        np.testing.assert_allclose(pose, want_pose, rtol=0, atol=1e-15)
        np.testing.assert_allclose(twist, want_twist, rtol=0, atol=1e-15)
        if profile == STEP:
            assert np.array_equal(pose, want_pose) and np.array_equal(twist, want_twist)
