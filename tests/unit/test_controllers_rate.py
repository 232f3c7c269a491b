"""Rate scheme (eq. 9) against hand-computed currents and finite differences of the kinematics."""

import numpy as np
import pytest

from fmus.common.errors import ModelError
from fmus.common.kinematics import Geometry, inverse_kinematics
from fmus.controllers.rate_controller.rate_control import (
    RateGains,
    desired_limbs,
    rate_control,
    valve_currents,
)

GEOM = Geometry.reference()
NOMINAL = np.array([0.0, 0.0, 1.40, 0.0, 0.0, 0.0])


def test_hand_computed_currents_and_sign():
    gains = RateGains(kp=2.0, kv=0.05, rated_current=0.015)
    L_d = np.full(6, 1.4)
    L = L_d + np.array([-0.001, 0.001, 0.0, 0.0, 0.002, -0.003])  # limb 1 too short by 1 mm
    Ldot = np.array([0.0, 0.0, 0.01, -0.02, 0.0, 0.0])
    i = valve_currents(gains, L, Ldot, L_d, np.zeros(6))
    # -2 * (-0.001) = +0.002 A: a too-short limb gets a positive (extending) current
    np.testing.assert_allclose(i, [0.002, -0.002, -0.0005, 0.001, -0.004, 0.006], atol=1e-15)


def test_currents_saturate_at_the_rated_current():
    gains = RateGains(kp=10.0, kv=0.0, rated_current=0.015)
    i = valve_currents(
        gains, np.array([1.0, 1.8, 1.4, 1.4, 1.4, 1.4]), np.zeros(6), np.full(6, 1.4), np.zeros(6)
    )
    np.testing.assert_allclose(i, [0.015, -0.015, 0, 0, 0, 0], atol=1e-15)


def test_desired_rates_are_the_time_derivative_of_the_desired_lengths():
    rng = np.random.default_rng(3)
    h = 1e-7
    for _ in range(5):
        pose = NOMINAL + np.concatenate([rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.2, 0.2, 3)])
        twist = rng.uniform(-0.3, 0.3, 6)
        L_d, Ldot_d = desired_limbs(GEOM, pose, twist)
        # move the pose along the twist: position by v h, attitude by exp(omega h) R
        from scipy.spatial.transform import Rotation

        def lengths(sign, pose=pose, twist=twist):
            R = Rotation.from_rotvec(sign * h * twist[3:]) * Rotation.from_euler("ZYX", pose[5:2:-1])
            gamma, beta, alpha = R.as_euler("ZYX")
            return inverse_kinematics(GEOM, np.r_[pose[:3] + sign * h * twist[:3], alpha, beta, gamma]).length

        np.testing.assert_allclose(Ldot_d, (lengths(1) - lengths(-1)) / (2 * h), rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(L_d, inverse_kinematics(GEOM, pose).length)


def test_whole_law_zero_at_the_setpoint_and_extends_when_too_low():
    gains = RateGains(kp=1.0, kv=0.0)
    L_nom = inverse_kinematics(GEOM, NOMINAL).length
    np.testing.assert_allclose(
        rate_control(GEOM, gains, NOMINAL, np.zeros(6), L_nom, np.zeros(6)), 0.0, atol=1e-15
    )
    up = NOMINAL + [0, 0, 0.002, 0, 0, 0]
    i = rate_control(GEOM, gains, up, np.zeros(6), L_nom, np.zeros(6))
    assert np.all(i > 0)  # every limb must extend to lift the platform
    np.testing.assert_allclose(i, inverse_kinematics(GEOM, up).length - L_nom, rtol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kp": -1.0, "kv": 0.0}, "kp"),
        ({"kp": 1.0, "kv": np.nan}, "kv"),
        ({"kp": 1.0, "kv": 0.0, "rated_current": 0.0}, "rated_current"),
    ],
)
def test_bad_gains_name_the_parameter(kwargs, match):
    with pytest.raises(ModelError, match=match):
        RateGains(**kwargs)


def test_non_positive_measured_length_is_refused():
    with pytest.raises(ModelError, match="L must be positive"):
        rate_control(GEOM, RateGains(1.0, 0.0), NOMINAL, np.zeros(6), np.zeros(6), np.zeros(6))
