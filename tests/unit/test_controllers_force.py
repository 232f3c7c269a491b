"""Force scheme (eqs. 10-11), orientation error, feed-forward and force control, checked against
hand computations and independent statics."""

import dataclasses

import numpy as np
import pytest

from fmus.common.errors import ModelError
from fmus.common.kinematics import Geometry, inverse_kinematics, jacobian_H, rotation_matrix
from fmus.common.parameters import REFERENCE
from fmus.controllers.force_controller.feedforward import EstimationWindow, GravityEstimator
from fmus.controllers.force_controller.force_control import (
    ConditionLimits,
    ForceControlLaw,
    ForceControlOptions,
    ForceGains,
    force_control,
    limb_forces,
    orientation_error,
    pose_error,
    pose_twist_from_limbs,
    spool_commands,
)

GEOM = Geometry.reference()
NOMINAL = np.array([0.0, 0.0, 1.40, 0.0, 0.0, 0.0])
GAINS = ForceGains(Kp=(1e6, 2e6, 3e6, 1e5, 2e5, 3e5), Kv=(1e4, 2e4, 3e4, 1e3, 2e3, 3e3), kf=1e-7, xs_max=5e-4)
LIMITS = ConditionLimits()


def random_pose(rng):
    return NOMINAL + np.concatenate([rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.2, 0.2, 3)])


def test_orientation_error_of_a_finite_single_axis_rotation():
    np.testing.assert_allclose(orientation_error([0, 0, 0.7], [0, 0, 0.2]), [0, 0, 0.5], atol=1e-14)
    np.testing.assert_allclose(orientation_error([0.4, 0, 0], [0, 0, 0]), [0.4, 0, 0], atol=1e-14)
    # measured attitude = exp(e) desired: rotate the desired attitude by the error, base frame
    rng = np.random.default_rng(5)
    for _ in range(10):
        euler, euler_d = rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.5, 0.5, 3)
        e = orientation_error(euler, euler_d)
        angle = np.linalg.norm(e)
        k = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]]) / angle
        R_e = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k  # Rodrigues
        np.testing.assert_allclose(R_e @ rotation_matrix(*euler_d), rotation_matrix(*euler), atol=1e-12)


def test_orientation_error_reduces_to_the_euler_angle_difference_near_zero():
    d = np.array([1e-4, -2e-4, 3e-4])
    np.testing.assert_allclose(orientation_error(d, np.zeros(3)), d, rtol=1e-3)
    np.testing.assert_allclose(
        pose_error(NOMINAL + np.r_[0.001, 0, 0, d], NOMINAL), np.r_[0.001, 0, 0, d], rtol=1e-3
    )


def test_wrench_of_the_desired_forces_is_the_pd_law_at_random_poses():
    rng = np.random.default_rng(7)
    for _ in range(20):
        pose, pose_d = random_pose(rng), random_pose(rng)
        twist, twist_d = rng.uniform(-0.2, 0.2, 6), rng.uniform(-0.2, 0.2, 6)
        out = force_control(GEOM, GAINS, LIMITS, pose_d, twist_d, pose, twist, np.zeros(6))
        e, edot = pose_error(pose, pose_d), twist - twist_d
        expected = -(np.array(GAINS.Kp) * e + np.array(GAINS.Kv) * edot)
        np.testing.assert_allclose(jacobian_H(GEOM, pose) @ out.F_des, expected, rtol=1e-10, atol=1e-6)


def test_hand_computed_heave_step_and_spool_saturation():
    # 2 mm too low: the wrench is +Kp_z * 0.002 = 6000 N up, shared by the six limbs of the
    # three-fold symmetric layout (payload centred)
    geom = Geometry.from_layout(dataclasses.replace(REFERENCE.joints, top_offset_x=0.0, top_offset_y=0.0))
    pose = NOMINAL - [0, 0, 0.002, 0, 0, 0]
    out = force_control(geom, GAINS, LIMITS, NOMINAL, np.zeros(6), pose, np.zeros(6), np.zeros(6))
    u_z = inverse_kinematics(geom, pose).unit[:, 2]
    np.testing.assert_allclose(out.F_des, 6000.0 / (6 * u_z), rtol=1e-9)
    np.testing.assert_allclose(out.xs, 1e-7 * out.F_des, rtol=1e-12)  # 1.07e-4 m, below saturation
    xs = spool_commands(GAINS, np.array([1e4, -1e4, 100.0, 0, 0, 0]), np.array([0, 0, 50.0, 0, 0, 0]))
    np.testing.assert_allclose(xs, [5e-4, -5e-4, 5e-6, 0, 0, 0], atol=1e-18)


def test_force_mode_replaces_the_position_term_in_the_selected_direction():
    rng = np.random.default_rng(11)
    pose, twist = random_pose(rng), rng.uniform(-0.1, 0.1, 6)
    mode = np.array([False, False, True, False, False, True])
    wrench_d = np.array([0, 0, 500.0, 0, 0, -20.0])
    out = force_control(
        GEOM, GAINS, LIMITS, NOMINAL, np.zeros(6), pose, twist, np.zeros(6), None, mode, wrench_d
    )
    w = jacobian_H(GEOM, pose) @ out.F_des
    e = pose_error(pose, NOMINAL)
    Kp, Kv = np.array(GAINS.Kp), np.array(GAINS.Kv)
    np.testing.assert_allclose(w[mode], wrench_d[mode] - Kv[mode] * twist[mode], rtol=1e-9)
    np.testing.assert_allclose(w[~mode], -(Kp * e + Kv * twist)[~mode], rtol=1e-9)


def test_badly_conditioned_H_is_refused_and_reported():
    H = np.eye(6)
    H[5, 5] = 1e-5
    with pytest.raises(ModelError, match="cond_H_max"):
        limb_forces(H, np.ones(6), LIMITS)
    F, cond = limb_forces(np.diag([1, 1, 1, 1, 1, 0.1]), np.ones(6), LIMITS)
    assert cond == pytest.approx(10.0)
    np.testing.assert_allclose(F, [1, 1, 1, 1, 1, 10])
    with pytest.raises(ModelError, match="cond_H_max"):
        limb_forces(np.zeros((6, 6)), np.ones(6), LIMITS)


def test_pose_and_twist_from_limb_measurements():
    rng = np.random.default_rng(13)
    pose, twist = random_pose(rng), rng.uniform(-0.2, 0.2, 6)
    L = inverse_kinematics(GEOM, pose).length
    Ldot = jacobian_H(GEOM, pose).T @ twist
    pose_fk, twist_fk = pose_twist_from_limbs(GEOM, L, Ldot, NOMINAL, LIMITS)
    np.testing.assert_allclose(pose_fk, pose, atol=1e-10)
    np.testing.assert_allclose(twist_fk, twist, atol=1e-9)


def holding_forces_from_statics(pose, params=REFERENCE):
    """Actuator forces that hold the platform still (independent statics, no controller code).

    Each limb: moment balance about its base joint (no joint friction) fixes the transverse part of
    the top-joint force; the axial balance of the upper part gives the actuator force. The top
    member's force and moment balance then fixes the six axial components (solved with numpy).
    """
    kin = inverse_kinematics(GEOM, pose)
    g = np.array([0.0, 0.0, -params.gravity])
    lb = params.limb
    t_force = []  # transverse force of limb i ON the top member
    for u, l in zip(kin.unit, kin.length, strict=True):
        moment_weight = (
            lb.m_lower * lb.b_lower + lb.m_upper * (l - lb.b_upper)
        ) * g  # about the base joint / l
        # limb: l u x f_top_on_limb + u x moment_weight = 0 -> transverse part of f_top_on_limb
        f_t = -(moment_weight - np.dot(moment_weight, u) * u) / l
        t_force.append(-f_t)
    t_force = np.array(t_force)
    # unknown axial parts a_i (force of limb on top along u_i): top member equilibrium
    A = np.vstack([kin.unit.T, np.cross(kin.r_top_joint, kin.unit).T])
    rhs = -np.concatenate(
        [params.top.mass * g + t_force.sum(axis=0), np.cross(kin.r_top_joint, t_force).sum(axis=0)]
    )
    a = np.linalg.solve(A, rhs)
    # upper part axially: F + m_upper g.u - a = 0 (top pushes the upper part with -a along u)
    return a - lb.m_upper * kin.unit @ g


def test_holding_forces_statics_sanity():
    F = holding_forces_from_statics(NOMINAL)
    u_z = inverse_kinematics(GEOM, NOMINAL).unit[:, 2]
    total_up = np.sum(F * u_z)
    m = REFERENCE.top.mass + 6 * REFERENCE.limb.m_upper
    # the actuators carry the top member and part of the limbs, not more than everything
    assert (
        REFERENCE.top.mass * REFERENCE.gravity
        < total_up
        < (m + 6 * REFERENCE.limb.m_lower) * REFERENCE.gravity
    )
    assert np.ptp(F) > 0.1 * np.mean(F)  # the payload offset loads the limbs unequally


@pytest.mark.parametrize("seed", [0, 1])
def test_feed_forward_estimate_matches_the_static_load(seed):
    rng = np.random.default_rng(seed)
    hold_pose = NOMINAL + np.r_[rng.uniform(-0.02, 0.02, 3), rng.uniform(-0.05, 0.05, 3)]
    F_hold = holding_forces_from_statics(hold_pose)
    opts = ForceControlOptions(gravity_ff=True, t_ff_start=0.01, t_ff_end=0.05)
    law = ForceControlLaw(GEOM, GAINS, LIMITS, opts, hold_pose)
    noise = np.random.default_rng(99)
    for t in np.arange(0.0, 0.0505, 0.001):
        law.evaluate(t, hold_pose, np.zeros(6), hold_pose, np.zeros(6), F_hold + noise.normal(0, 5.0, 6))
    # after the window, at zero pose error the desired forces are the holding forces
    out = law.evaluate(0.06, hold_pose, np.zeros(6), hold_pose, np.zeros(6), F_hold)
    np.testing.assert_allclose(out.F_des, F_hold, rtol=0.01)
    # and 2 mm higher the feed-forward still matches the static load there
    moved = hold_pose + [0, 0, 0.002, 0, 0, 0]
    out = law.evaluate(0.2, moved, np.zeros(6), moved, np.zeros(6), F_hold)
    np.testing.assert_allclose(out.F_des, holding_forces_from_statics(moved), rtol=0.01)
    # the estimated vertical load: top member weight plus the upper limbs' share
    assert law.w_ff[2] > REFERENCE.top.mass * REFERENCE.gravity


def test_holding_forces_match_the_rigid_body_module_when_it_exists():
    rigid_body = pytest.importorskip("fmus.platform_dynamics.rigid_body")
    if not hasattr(rigid_body, "holding_forces"):
        pytest.skip("rigid_body.holding_forces not available yet")
    try:
        F = rigid_body.holding_forces(GEOM, REFERENCE, NOMINAL)
    except TypeError:
        pytest.skip("rigid_body.holding_forces has a different signature")
    np.testing.assert_allclose(F, holding_forces_from_statics(NOMINAL), rtol=0.01)


def test_estimator_window_semantics():
    est = GravityEstimator(EstimationWindow(0.1, 0.2))
    w = np.arange(6.0)
    assert not est.update(0.05, 100 * w).any()  # before: no sample, no feed-forward
    assert not est.update(0.1, w).any()  # inside: sampled, still no feed-forward (PD holds)
    assert not est.update(0.2, 3 * w).any()
    np.testing.assert_allclose(est.update(0.21, 1000 * w), 2 * w)  # after: frozen mean
    assert est.samples == 2
    empty = GravityEstimator(EstimationWindow(0.1, 0.1005))
    with pytest.raises(ModelError, match="no sample"):
        empty.update(0.2, w)
    with pytest.raises(ModelError, match="t_ff_end"):
        EstimationWindow(0.2, 0.1)


def test_feed_forward_off_gives_the_plain_pd_law():
    law = ForceControlLaw(GEOM, GAINS, LIMITS, ForceControlOptions(), NOMINAL)
    out = law.evaluate(1.0, NOMINAL, np.zeros(6), NOMINAL, np.zeros(6), np.full(6, 400.0))
    np.testing.assert_allclose(out.F_des, 0.0, atol=1e-9)
    np.testing.assert_allclose(out.xs, -4e-5, rtol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"Kp": (1.0,) * 5}, "Kp"),
        ({"Kv": (-1.0,) * 6}, "Kv"),
        ({"kf": np.nan}, "kf"),
        ({"xs_max": 0.0}, "xs_max"),
    ],
)
def test_bad_gains_name_the_parameter(kwargs, match):
    base = {"Kp": (1.0,) * 6, "Kv": (1.0,) * 6, "kf": 1e-7}
    with pytest.raises(ModelError, match=match):
        ForceGains(**(base | kwargs))


def test_bad_condition_limits():
    with pytest.raises(ModelError, match="cond_H_warn"):
        ConditionLimits(warn=100.0, max=10.0)
