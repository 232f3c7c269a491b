"""The linear analysis at any pose and payload: the nominal numbers unchanged, the payload in the mass
matrix, the gain pencil against direct assembly, the modal step response against a matrix exponential."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from fmus.controllers.design.gains import DEFAULT_FORCE_GAINS, DEFAULT_RATE_GAINS
from fmus.controllers.design.linear_analysis import (
    closed_loop_poles,
    full_state_matrix,
    gain_margin,
    gain_pencil,
    linear_model,
    scaled_gains,
    setpoint_input_matrix,
    step_response,
)

GAINS = {"rate": DEFAULT_RATE_GAINS, "force": DEFAULT_FORCE_GAINS}
OFF = np.array([0.3, 0.2, 1.5, 0.1, 0.2, 0.3])


@pytest.mark.parametrize("scheme", ["rate", "force"])
def test_nominal_pose_and_reference_payload_give_todays_model(scheme):
    a, b = linear_model(), linear_model(np.array([0.0, 0.0, 1.4, 0, 0, 0]), top_mass=250.0)
    np.testing.assert_array_equal(a.M6, b.M6)
    np.testing.assert_array_equal(closed_loop_poles(a, scheme, GAINS[scheme]),
                                  closed_loop_poles(b, scheme, GAINS[scheme]))


def test_payload_adds_its_mass_to_the_translational_block_only():
    a, b = linear_model(OFF, top_mass=250.0), linear_model(OFF, top_mass=400.0)
    d = b.M6 - a.M6
    np.testing.assert_allclose(d[:3, :3], 150.0 * np.eye(3), atol=1e-9)
    d[:3, :3] = 0.0
    np.testing.assert_allclose(d, 0.0, atol=1e-9)


def _margin_by_direct_assembly(model, scheme, gains, rel_tol=1e-3):
    """The margin by bisection on the eigenvalues of the directly assembled scaled-gain matrices."""
    def stable(f):
        return np.max(closed_loop_poles(model, scheme, scaled_gains(gains, f)).real) < 0
    lo, hi = 1.0, 2.0
    while stable(hi):
        lo, hi = hi, 2 * hi
    while hi / lo > 1 + rel_tol:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


@pytest.mark.parametrize("scheme", ["rate", "force"])
@pytest.mark.parametrize("pose", [None, OFF])
def test_gain_pencil_and_margin_against_direct_assembly(scheme, pose):
    model = linear_model(pose, top_mass=150.0 if pose is not None else None)
    g = GAINS[scheme]
    R0, R1, R2 = gain_pencil(model, scheme, g)
    for f in (0.3, 1.7, 3.1):
        p_pencil = np.sort_complex(np.linalg.eigvals(R0 + f * R1 + f * f * R2))
        p_direct = np.sort_complex(closed_loop_poles(model, scheme, scaled_gains(g, f)))
        np.testing.assert_allclose(p_pencil, p_direct, rtol=1e-8, atol=1e-6)
    assert gain_margin(model, scheme, g) == pytest.approx(_margin_by_direct_assembly(model, scheme, g),
                                                          rel=2e-3)


def test_rate_margin_at_the_nominal_pose_is_the_documented_one():
    # README: "the linearised model puts the limit at 2.26 x the tuned gain"
    assert gain_margin(linear_model(), "rate", DEFAULT_RATE_GAINS) == pytest.approx(2.26, abs=0.01)


@pytest.mark.parametrize("scheme", ["rate", "force"])
def test_modal_step_response_matches_the_matrix_exponential(scheme):
    model = linear_model(OFF, top_mass=150.0)
    g = GAINS[scheme]
    step = np.array([0.0, 0.0, 2e-3, 0.0, 0.0, 0.0])
    A = full_state_matrix(model, scheme, g)
    b = setpoint_input_matrix(model, scheme, g) @ step
    n = A.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n], aug[:n, n] = A, b  # x' = A x + b, driven by a constant state
    t_check = (0.005, 0.02, 0.3) if scheme == "rate" else (0.002, 0.01, 0.04)
    r = step_response(model, scheme, g, step, np.array(t_check))
    for k, t in enumerate(t_check):
        x = (expm(aug * t) @ np.r_[np.zeros(n), 1.0])[:n]
        np.testing.assert_allclose(r.q[k], x[:6], rtol=1e-6, atol=1e-12)
    # the pose settles on the command (to the small static error the leakage leaves, < 0.1 %)
    late = step_response(model, scheme, g, step, np.array([60.0 if scheme == "rate" else 2.0]))
    np.testing.assert_allclose(late.q[0], step, atol=2e-6)


def test_an_unstable_loop_has_a_margin_below_one_and_is_stable_below_it():
    # off-centre with a heavy payload the rate scheme's lateral oil-column mode is unstable
    model = linear_model(OFF, top_mass=400.0)
    assert np.max(closed_loop_poles(model, "rate", DEFAULT_RATE_GAINS).real) > 0
    with pytest.raises(Exception, match="unstable"):
        gain_margin(model, "rate", DEFAULT_RATE_GAINS)
    f = gain_margin(model, "rate", DEFAULT_RATE_GAINS, allow_unstable=True)
    assert 0 < f < 1
    for factor, is_stable in ((0.99 * f, True), (1.01 * f, False)):
        poles = closed_loop_poles(model, "rate", scaled_gains(DEFAULT_RATE_GAINS, factor))
        assert (np.max(poles.real) < 0) == is_stable
