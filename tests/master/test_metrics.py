"""Step-response metrics against analytic responses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.metrics import pose_step_metrics, step_metrics

T = np.linspace(0.0, 2.0, 200001)


def test_first_order_response():
    tau, t0 = 0.1, 0.5
    y = np.where(t0 <= T, 1 - np.exp(-(T - t0) / tau), 0.0)
    m = step_metrics(T, y, t0, 0.0, 1.0)
    assert m.rise_time == pytest.approx(tau * math.log(9), rel=1e-5)
    assert m.settling_time == pytest.approx(tau * math.log(50), rel=1e-5)
    assert m.overshoot == 0.0
    assert m.steady_state_error == pytest.approx(math.exp(-1.5 / tau), abs=1e-12)
    assert m.settling_time_5 == pytest.approx(tau * math.log(20), rel=1e-5)
    assert m.time_to_98 == pytest.approx(tau * math.log(50), rel=1e-5)


def test_second_order_overshoot_and_settling_of_a_negative_step():
    zeta, wn = 0.3, 20.0
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    r = 1 - np.exp(-zeta * wn * T) * np.sin(wd * T + phi) / math.sqrt(1 - zeta**2)
    y = 2.0 - 0.5 * r  # step from 2.0 down to 1.5
    m = step_metrics(T, y, 0.0, 2.0, 1.5)
    assert m.overshoot == pytest.approx(math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=1e-4)
    # settling: last time the response leaves the 2 % band around its final value (brute force)
    outside = np.nonzero(np.abs(y - y[-1]) > 0.02 * 0.5)[0][-1]
    assert T[outside] <= m.settling_time <= T[outside + 1]
    assert m.settling_time < 4 / (zeta * wn) * 1.2
    outside5 = np.nonzero(np.abs(y - y[-1]) > 0.05 * 0.5)[0][-1]
    assert T[outside5] <= m.settling_time_5 <= T[outside5 + 1] and m.settling_time_5 < m.settling_time
    # first reaching 98 % of the move: before the first peak, long before settling
    first = np.nonzero(r >= 0.98)[0][0]
    assert T[first - 1] <= m.time_to_98 <= T[first] < math.pi / wd


def test_steady_state_error_does_not_hide_settling():
    y = np.where(T >= 0.1, 0.5, 0.0)  # settles at once, half-way to the command
    m = step_metrics(T, y, 0.1, 0.0, 1.0)
    assert m.rise_time == 0.0 and m.settling_time == 0.0
    assert m.steady_state_error == pytest.approx(0.5)
    assert math.isnan(m.time_to_98)  # it never covers 98 % of the commanded move


def test_still_moving_at_the_end_gives_nan():
    y = np.where(T >= 0.1, (T - 0.1) / (T[-1] - 0.1), 0.0)  # a ramp that reaches the end value last
    m = step_metrics(T, y, 0.1, 0.0, 1.0)
    assert math.isnan(m.settling_time)


def test_bad_step_is_refused():
    with pytest.raises(ValueError, match="non-zero"):
        step_metrics(T, T, 0.0, 1.0, 1.0)


def test_pose_helper_finds_the_commanded_axis_and_the_other_axes():
    t0, tau = 0.2, 0.05
    z = 1.4 + np.where(t0 <= T, 0.002 * (1 - np.exp(-(T - t0) / tau)), 0.0)
    x = 1e-5 * np.sin(40 * (T - t0)) * (t0 <= T)
    cols = {
        "time": T,
        "setpoint.z": np.where(t0 <= T, 1.402, 1.4),
        "setpoint.x": np.zeros_like(T),
        "platform.z": z,
        "platform.x": x,
        "platform.y": np.zeros_like(T),
    }
    pm = pose_step_metrics(cols)
    assert pm.axis == "z" and pm.step.t_step == pytest.approx(t0, abs=1e-5)
    assert pm.step.y0 == 1.4 and pm.step.y_final == 1.402
    assert pm.step.rise_time == pytest.approx(tau * math.log(9), rel=1e-3)
    assert pm.other_peak_deviation["x"] == pytest.approx(1e-5, rel=1e-3)
    assert pm.other_peak_deviation["y"] == 0.0
    # integral of |1e-5 sin(40 tau)| over the 0.3 s window: whole half-waves of area 2e-5/40 each
    # (40 * 0.3 = 12 rad = 3.82 half-waves) plus the analytic area of the partial last one
    w = 40 * 0.3
    n_half = int(w // math.pi)
    expected = 1e-5 / 40 * (2 * n_half + (1 - math.cos(w - n_half * math.pi)))
    assert pm.other_integral_deviation["x"] == pytest.approx(expected, rel=1e-3)
    assert "commanded axis z" in pm.summary() and "integral deviation x" in pm.summary()
    assert pose_step_metrics({"time": T, "platform.z": z}) is None
