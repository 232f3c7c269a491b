"""Setpoint profiles against analytic values and finite differences (pose <-> twist)."""

import numpy as np
import pytest

from fmus.common.errors import ModelError
from fmus.common.kinematics import rotation_matrix
from fmus.controllers.setpoint.setpoint import SINE, SMOOTH, STEP, SetpointParameters, quintic, setpoint

NOMINAL = np.array([0.0, 0.0, 1.40, 0.0, 0.0, 0.0])


def test_default_is_the_papers_2mm_step_at_0_1_s():
    params = SetpointParameters()
    assert params.profile == STEP
    pose, twist = setpoint(params, 0.0999)
    np.testing.assert_array_equal(pose, NOMINAL)
    pose, twist = setpoint(params, 0.1)
    np.testing.assert_allclose(pose, NOMINAL + [0, 0, 0.002, 0, 0, 0], atol=1e-15)
    np.testing.assert_array_equal(twist, np.zeros(6))


def test_quintic_has_zero_velocity_and_acceleration_at_both_ends():
    for tau in (0.0, 1.0):
        _, ds, d2s = quintic(tau)
        assert ds == 0.0 and d2s == 0.0
    assert quintic(0.5)[0] == pytest.approx(0.5)
    assert quintic(0.0)[0] == 0.0 and quintic(1.0)[0] == 1.0
    # derivatives against central differences
    h = 1e-6
    for tau in (0.1, 0.37, 0.8):
        s_p, ds_p, _ = quintic(tau + h)
        s_m, ds_m, _ = quintic(tau - h)
        assert quintic(tau)[1] == pytest.approx((s_p - s_m) / (2 * h), rel=1e-7)
        assert quintic(tau)[2] == pytest.approx((ds_p - ds_m) / (2 * h), rel=1e-6)


def test_smooth_profile_reaches_the_final_pose_and_peak_speed():
    p1 = (0.01, -0.02, 1.45, 0.05, -0.04, 0.1)
    params = SetpointParameters(profile=SMOOTH, pose_1=p1, t_start=0.2, duration=0.5)
    np.testing.assert_array_equal(setpoint(params, 0.1)[0], NOMINAL)
    np.testing.assert_allclose(setpoint(params, 0.7)[0], p1, atol=1e-15)
    np.testing.assert_allclose(setpoint(params, 0.45)[0], (NOMINAL + np.array(p1)) / 2, atol=1e-15)
    # peak linear speed of the quintic: 15/8 * distance / duration at mid-move
    _, twist = setpoint(params, 0.45)
    np.testing.assert_allclose(twist[:3], 1.875 * (np.array(p1[:3]) - NOMINAL[:3]) / 0.5, rtol=1e-12)


@pytest.mark.parametrize("profile", [SMOOTH, SINE])
def test_twist_is_the_time_derivative_of_the_pose(profile):
    params = SetpointParameters(
        profile=profile,
        pose_0=(0.01, 0.02, 1.39, 0.1, -0.2, 0.3),
        pose_1=(0.03, -0.01, 1.42, -0.2, 0.1, 0.5),
        t_start=0.05,
        duration=0.4,
        amplitude=(0.01, 0.02, 0.005, 0.1, 0.15, 0.2),
        frequency=(1.0, 2.0, 0.5, 1.5, 0.7, 1.1),
        phase=(0.0, 0.3, 0.0, -0.5, 0.2, 1.0),
    )
    h = 1e-6
    for t in (0.1, 0.23, 0.31):
        pose, twist = setpoint(params, t)
        p_plus, p_minus = setpoint(params, t + h)[0], setpoint(params, t - h)[0]
        np.testing.assert_allclose(twist[:3], (p_plus[:3] - p_minus[:3]) / (2 * h), rtol=1e-6, atol=1e-9)
        # angular velocity from the rotation matrices: Rdot R^T = skew(omega)
        W = (
            (rotation_matrix(*p_plus[3:]) - rotation_matrix(*p_minus[3:]))
            / (2 * h)
            @ rotation_matrix(*pose[3:]).T
        )
        np.testing.assert_allclose(twist[3:], [W[2, 1], W[0, 2], W[1, 0]], rtol=1e-6, atol=1e-8)


def test_sine_is_added_to_the_initial_pose_from_t_start():
    params = SetpointParameters(
        profile=SINE, t_start=0.1, amplitude=(0, 0, 0.003, 0, 0, 0), frequency=(0, 0, 2.0, 0, 0, 0)
    )
    np.testing.assert_array_equal(setpoint(params, 0.05)[0], NOMINAL)
    pose, twist = setpoint(params, 0.1 + 0.125)  # quarter period of 2 Hz
    assert pose[2] == pytest.approx(1.403, abs=1e-12)
    assert twist[2] == pytest.approx(0.0, abs=1e-12)
    pose, twist = setpoint(params, 0.1)
    assert twist[2] == pytest.approx(0.003 * 2 * np.pi * 2.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"profile": 5}, "profile"),
        ({"profile": SMOOTH, "duration": 0.0}, "duration"),
        ({"pose_1": (0, 0, 1.4)}, "pose_1"),
        ({"amplitude": (np.nan,) * 6}, "amplitude"),
        ({"frequency": (-1.0,) * 6}, "frequency"),
        ({"pose_0": (0, 0, 1.4, 0, 1.6, 0)}, "pose_0 beta"),
        ({"t_start": np.inf}, "t_start"),
    ],
)
def test_bad_parameters_name_the_parameter(kwargs, match):
    with pytest.raises(ModelError, match=match):
        SetpointParameters(**kwargs)
