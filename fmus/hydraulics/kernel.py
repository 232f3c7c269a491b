"""The actuator's sub-step loop, `advance_kernel`: the one integrator of `ActuatorStepper.advance`.

Spool by its exact zero-order-hold transition, pressures by ROS2 with the analytic Jacobian of
`fmus.hydraulics.cylinder.pressure_rates_and_jacobian` (the one source of the pressure equations,
compiled into this loop). Compiled with numba through `fmus.common.jit` where it is present; the
same function runs as plain Python otherwise (`AVAILABLE` False or STEWART_NO_NUMBA=1).

The pressure constants travel as one float64 array packed once per `ActuatorStepper` by
`pack_constants`, in the field order of `PressureConstants` (`CONSTANT_NAMES`); in plain Python the
`PressureConstants` record itself is passed (indexing a tuple is cheaper there). The loop never
raises: it returns a status (`STATUS_OK`, `STATUS_NOT_FINITE`) and the caller raises the ModelError.
"""

from __future__ import annotations

import math

import numpy as np

from fmus.common.jit import AVAILABLE, stable_cache_jit
from fmus.hydraulics.cylinder import PressureConstants, pressure_rates_and_jacobian

CONSTANT_NAMES = PressureConstants._fields
STATUS_OK = 0
STATUS_NOT_FINITE = 1
#: position of the pressure floor p_cav in the packed constants
_P_CAV = CONSTANT_NAMES.index("p_cav")

__all__ = [
    "AVAILABLE", "CONSTANT_NAMES", "STATUS_NOT_FINITE", "STATUS_OK", "advance_kernel", "pack_constants",
]


def pack_constants(k: PressureConstants) -> np.ndarray:
    """The constants as a contiguous float64 array in `CONSTANT_NAMES` order."""
    return np.array([float(getattr(k, name)) for name in CONSTANT_NAMES], dtype=np.float64)


@stable_cache_jit
def advance_kernel(p1, p2, xs, vs, target, L, Ldot, n, hs, gamma, x_max, servo,  # noqa: ANN001, ANN201
                     phi_a, phi_b, phi_c, phi_d, kc):
    """(status, p1, p2, xs, vs) after `n` sub-steps of `hs` s; `phi_*` is the spool's transition
    matrix over `hs` (row-major, `valves.SpoolTransition`), `servo` True for the second-order
    servovalve; L is extrapolated with the held rate Ldot within the step."""
    p_cav = kc[_P_CAV]
    gh = gamma * hs
    for j in range(n):
        L0 = L + Ldot * (j * hs)
        L1 = L0 + Ldot * hs
        x0 = -x_max if xs < -x_max else (x_max if xs > x_max else xs)
        e = xs - target
        if servo:
            xs, vs = target + phi_a * e + phi_b * vs, phi_c * e + phi_d * vs
        else:
            xs, vs = target + phi_a * e, 0.0
        x1 = -x_max if xs < -x_max else (x_max if xs > x_max else xs)
        f1, f2, j11, j12, j21, j22 = pressure_rates_and_jacobian(p1, p2, x0, L0, Ldot, kc, True)
        # W = I - gamma hs J, solved by Cramer's rule
        w11 = 1.0 - gh * j11
        w12 = -gh * j12
        w21 = -gh * j21
        w22 = 1.0 - gh * j22
        det = w11 * w22 - w12 * w21
        a1 = (w22 * f1 - w12 * f2) / det
        a2 = (w11 * f2 - w21 * f1) / det
        g1, g2, _, _, _, _ = pressure_rates_and_jacobian(p1 + hs * a1, p2 + hs * a2, x1, L1, Ldot, kc, False)
        g1 -= 2.0 * a1
        g2 -= 2.0 * a2
        b1 = (w22 * g1 - w12 * g2) / det
        b2 = (w11 * g2 - w21 * g1) / det
        p1 += hs * (1.5 * a1 + 0.5 * b1)
        p2 += hs * (1.5 * a2 + 0.5 * b2)
        if p1 < p_cav:
            p1 = p_cav
        if p2 < p_cav:
            p2 = p_cav
    status = STATUS_OK if (math.isfinite(p1) and math.isfinite(p2)) else STATUS_NOT_FINITE
    return status, p1, p2, xs, vs
