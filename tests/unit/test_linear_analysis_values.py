"""The linear analysis built from the FMUs' own parameter objects (what an archive's values give)."""

from __future__ import annotations

import numpy as np
import pytest

from fmus.controllers.design.gains import DEFAULT_FORCE_GAINS, DEFAULT_RATE_GAINS
from fmus.controllers.design.linear_analysis import (
    closed_loop_poles,
    gain_margin,
    linear_model,
    linear_model_from_values,
)
from fmus.hydraulics.table import VARIABLES as ACTUATOR_VARIABLES
from fmus.platform_dynamics.table import VARIABLES as PLATFORM_VARIABLES


def start_values(**actuator) -> dict[str, dict[str, object]]:
    """The values of an archive with every start value, actuator parameters overridden."""
    return {"platform": {v.name: v.start for v in PLATFORM_VARIABLES},
            "actuator1": {**{v.name: v.start for v in ACTUATOR_VARIABLES}, **actuator}}


def test_start_values_give_the_reference_model():
    """Two paths to the same model: REFERENCE's PlatformParameters, and the FMUs' converters
    (geometry_from_values, rigid_body_parameters -> the PlatformDynamics mass matrix, actuator_parameters)."""
    ref, fmu = linear_model(), linear_model_from_values(start_values())
    assert fmu.actuator == ref.actuator and fmu.actuators == ref.actuators
    np.testing.assert_allclose(fmu.M6, ref.M6, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fmu.H, ref.H, rtol=0, atol=1e-15)
    for scheme, gains in (("rate", DEFAULT_RATE_GAINS), ("force", DEFAULT_FORCE_GAINS)):
        np.testing.assert_allclose(np.sort_complex(closed_loop_poles(fmu, scheme, gains)),
                                   np.sort_complex(closed_loop_poles(ref, scheme, gains)), rtol=1e-9)


@pytest.mark.parametrize("factor", [0.5, 2.0])
def test_a_bulk_modulus_in_the_values_reaches_the_gain_margin(factor):
    """beta set in the archive: the hydraulic stiffness beta (A2^2/V2 + A1^2/V1) and the force-rate
    gain scale exactly with it, and the rate loop's gain margin changes (by more than its bisection
    tolerance, 1e-3)."""
    base = linear_model_from_values(start_values())
    beta = base.actuator.beta
    changed = linear_model_from_values(start_values(beta=factor * beta))
    assert changed.actuator.stiffness == pytest.approx(factor * base.actuator.stiffness, rel=1e-14)
    assert changed.actuator.force_rate_gain == pytest.approx(
        factor * base.actuator.force_rate_gain, rel=1e-14)
    m0 = gain_margin(base, "rate", DEFAULT_RATE_GAINS)
    m1 = gain_margin(changed, "rate", DEFAULT_RATE_GAINS)
    assert abs(m1 / m0 - 1.0) > 3e-3


def test_hydraulic_mode_frequency_follows_sqrt_beta():
    """The analytic dependence: with the valves and controller gains at zero the poles are the
    oil-column modes of M6 qdd + H K_h H^T q = 0 (K_h = diag of each limb's beta (A2^2/V2 + A1^2/V1)),
    omega^2 = eig(M6^-1 H K_h H^T) ~ beta; the full
    linear model's poles at zero gain agree with that and scale with sqrt(beta)."""
    zero = type(DEFAULT_FORCE_GAINS)(Kp=(0.0,) * 6, Kv=(0.0,) * 6, kf=0.0)
    freqs = []
    for beta in (1e9, 4e9):
        model = linear_model_from_values(start_values(beta=beta, c=0.0, K1=0.0))
        K_h = np.diag([a.stiffness for a in model.actuators])
        analytic = np.sqrt(np.linalg.eigvals(np.linalg.solve(model.M6, model.H @ K_h @ model.H.T)).real)
        poles = closed_loop_poles(model, "force", zero)
        oscillating = np.sort(np.abs(poles[np.abs(poles.imag) > 1.0].imag))
        np.testing.assert_allclose(np.unique(oscillating.round(6))[-6:], np.sort(analytic), rtol=1e-6)
        freqs.append(np.sort(analytic))
    np.testing.assert_allclose(freqs[1] / freqs[0], 2.0, rtol=1e-12)
