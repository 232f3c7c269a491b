"""Compiled sub-step loop of `ActuatorStepper.advance` (numba through `fmus.common.jit`).

`advance_kernel` is the same arithmetic, in the same order, as the readable Python loop in
`fmus.hydraulics.actuator.ActuatorStepper.advance_reference` (which calls
`fmus.hydraulics.cylinder.pressure_rates`): spool by its exact transition, pressures by ROS2 with
the analytic Jacobian. That Python loop stays the reference (tests/unit/test_hydraulics_kernel.py)
and the fallback without numba (`AVAILABLE` False or STEWART_NO_NUMBA=1).

The pressure constants travel as one float64 array packed once per `ActuatorStepper` by
`pack_constants`, in the field order of `PressureConstants` (`CONSTANT_NAMES`). The kernel never
raises: it returns a status (`STATUS_OK`, `STATUS_NOT_FINITE`) and the caller raises the ModelError.
"""

from __future__ import annotations

import math

import numpy as np

from fmus.common.jit import AVAILABLE, stable_cache_jit
from fmus.hydraulics.cylinder import PressureConstants

CONSTANT_NAMES = PressureConstants._fields
STATUS_OK = 0
STATUS_NOT_FINITE = 1

__all__ = [
    "AVAILABLE", "CONSTANT_NAMES", "STATUS_NOT_FINITE", "STATUS_OK", "advance_kernel", "pack_constants",
]


def pack_constants(k: PressureConstants) -> np.ndarray:
    """The constants as a contiguous float64 array in `CONSTANT_NAMES` order."""
    return np.array([float(getattr(k, name)) for name in CONSTANT_NAMES], dtype=np.float64)


@stable_cache_jit
def _rates(p1, p2, x_open, L, Ldot, kc, jacobian):  # noqa: ANN001, ANN202 (numba kernel)
    """`cylinder.pressure_rates` on the packed constants; always returns six values (zeros for the
    Jacobian when `jacobian` is False)."""
    A1 = kc[0]
    A2 = kc[1]
    b1 = kc[2]
    b2 = kc[3]
    V01 = kc[4]
    V02 = kc[5]
    beta = kc[6]
    ps = kc[7]
    pr = kc[8]
    K1 = kc[9]
    Ks = kc[10]
    d2 = kc[11]
    p_cav = kc[12]
    dp_cav = kc[13]
    p_rel = kc[14]
    K_rel = kc[15]
    x = L - b2
    xc = x
    if xc < 0.0:
        xc = 0.0
    elif xc > b1:
        xc = b1
    V1 = A1 * (b1 - xc) + V01
    V2 = A2 * xc + V02
    v = Ldot if 0.0 < x < b1 else 0.0
    if x_open >= 0.0:
        da = ps - p2
        db = p1 - pr
    else:
        da = p2 - pr
        db = ps - p1
    ra = (da * da + d2) ** -0.25
    rb = (db * db + d2) ** -0.25
    Q2 = Ks * x_open * da * ra
    Q1 = Ks * x_open * db * rb
    qL = K1 * (p1 - p2)
    n2 = Q2 + qL - A2 * v
    n1 = -Q1 - qL + A1 * v
    rel2 = p2 > p_rel
    rel1 = p1 > p_rel
    if rel2:
        n2 -= K_rel * (p2 - p_rel)
    if rel1:
        n1 -= K_rel * (p1 - p_rel)
    c2 = beta / V2
    c1 = beta / V1
    cav2 = n2 < 0.0 and p2 < p_cav + dp_cav
    cav1 = n1 < 0.0 and p1 < p_cav + dp_cav
    s2 = max(p2 - p_cav, 0.0) / dp_cav if cav2 else 1.0
    s1 = max(p1 - p_cav, 0.0) / dp_cav if cav1 else 1.0
    dp2 = c2 * s2 * n2
    dp1 = c1 * s1 * n1
    if not jacobian:
        return dp1, dp2, 0.0, 0.0, 0.0, 0.0
    ax = Ks * abs(x_open)
    ga = ra * (1.0 - 0.5 * da * da / (da * da + d2))
    gb = rb * (1.0 - 0.5 * db * db / (db * db + d2))
    j22 = c2 * s2 * (-ax * ga - K1 - (K_rel if rel2 else 0.0))
    j21 = c2 * s2 * K1
    j11 = c1 * s1 * (-ax * gb - K1 - (K_rel if rel1 else 0.0))
    j12 = c1 * s1 * K1
    if cav2 and p2 > p_cav:
        j22 += c2 * n2 / dp_cav
    if cav1 and p1 > p_cav:
        j11 += c1 * n1 / dp_cav
    return dp1, dp2, j11, j12, j21, j22


@stable_cache_jit
def advance_kernel(p1, p2, xs, vs, target, L, Ldot, n, hs, gamma, x_max, servo,  # noqa: ANN001, ANN201
                   phi_a, phi_b, phi_c, phi_d, kc):
    """(status, p1, p2, xs, vs) after `n` sub-steps of `hs` s; `phi_*` is the spool's transition
    matrix over `hs` (row-major), `servo` True for the second-order servovalve."""
    p_cav = kc[12]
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
        f1, f2, j11, j12, j21, j22 = _rates(p1, p2, x0, L0, Ldot, kc, True)
        w11 = 1.0 - gh * j11
        w12 = -gh * j12
        w21 = -gh * j21
        w22 = 1.0 - gh * j22
        det = w11 * w22 - w12 * w21
        a1 = (w22 * f1 - w12 * f2) / det
        a2 = (w11 * f2 - w21 * f1) / det
        g1, g2, _, _, _, _ = _rates(p1 + hs * a1, p2 + hs * a2, x1, L1, Ldot, kc, False)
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
