"""The servovalve spool's closed-form transition `valves._servo_expm` against scipy.linalg.expm over
the whole plausible parameter range (complex, repeated and real eigenvalues, at and around the
repeated root), against a 40-digit Taylor series with scaling and squaring (an independent
formulation, exact to double precision), and against Liouville's formula det = e^(trace)."""

from __future__ import annotations

import math
from decimal import Decimal, localcontext

import numpy as np
import pytest
from scipy.linalg import expm

from fmus.hydraulics.valves import SERVO, SpoolTransition, _servo_expm

#: damping ratios: lightly damped to strongly overdamped, and the repeated root approached from both
#: sides down to one ulp (the catalogue servovalves are 0.5-1.1; zeta_v accepts any positive value)
ZETAS = sorted({*np.geomspace(0.02, 20.0, 41).tolist(), 1.0,
                *(1.0 + s * 10.0 ** -k for k in range(1, 17) for s in (-1, 1)),
                math.nextafter(1.0, 0.0), math.nextafter(1.0, 2.0)})
OMEGAS = tuple(2 * math.pi * f for f in (10.0, 60.0, 150.0, 400.0, 1000.0))  # rad/s
#: the spool sub-step (h_sub, 0.1 ms by default, or a shorter last one) up to a whole 10 ms step
STEPS = (1e-8, 1e-6, 1e-5, 1e-4, 3e-4, 1e-3, 1e-2)
EPS = np.finfo(float).eps


def _matrix(w: float, z: float) -> np.ndarray:
    return np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])


def _relative(ours: tuple[float, ...], reference: np.ndarray, w: float) -> float:
    """Largest difference relative to the largest entry, in the spool's own scale (xs, vs / w), in
    which the transition's entries are all of order e^(-z w h): [[m00, w m01], [m10 / w, m11]]."""
    scale = np.array([[1.0, w], [1.0 / w, 1.0]])
    a, b = np.reshape(ours, (2, 2)) * scale, reference * scale
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_matches_scipy_expm_over_the_parameter_range():
    """To a few ulps up to 1 ms; at 10 ms and 1 kHz (w h = 63, e^(-w h) ~ 1e-27) scipy's scaling
    and squaring is the one that drifts (the series test below shows which is exact)."""
    diff = {(w, z, h): _relative(_servo_expm(w, z, h), expm(_matrix(w, z) * h), w)
            for w in OMEGAS for z in ZETAS for h in STEPS}
    assert max(d for (_, _, h), d in diff.items() if h <= 1e-3) < 64 * EPS
    assert max(diff.values()) < 2e-12


def _taylor_expm(w: float, z: float, h: float, digits: int = 40) -> np.ndarray:
    """expm(A h) in Decimal: the Taylor series of A h / 2^k, squared k times (A h exactly as the
    doubles w, z, h give it)."""
    with localcontext() as ctx:
        ctx.prec = digits
        W, Z, Hd = Decimal(w), Decimal(z), Decimal(h)
        a = [[Decimal(0), Hd], [-W * W * Hd, -2 * Z * W * Hd]]
        norm = max(abs(a[1][0]) + abs(a[0][0]), abs(a[0][1]) + abs(a[1][1]))
        k = max(0, int(math.ceil(math.log2(float(norm) + 1e-300))) + 4)
        a = [[x / (2**k) for x in row] for row in a]

        def mul(p, q):
            return [[p[i][0] * q[0][j] + p[i][1] * q[1][j] for j in range(2)] for i in range(2)]

        total = [[Decimal(1), Decimal(0)], [Decimal(0), Decimal(1)]]
        term = [row[:] for row in total]
        for n in range(1, 60):
            term = [[x / n for x in row] for row in mul(term, a)]
            total = [[total[i][j] + term[i][j] for j in range(2)] for i in range(2)]
        for _ in range(k):
            total = mul(total, total)
        return np.array([[float(x) for x in row] for row in total])


@pytest.mark.parametrize("z", [0.05, 0.7, 1 - 1e-12, 1 - 1e-7, 1.0, 1 + 1e-7, 1 + 1e-12, 1.1, 3.0, 7.1, 20.0])
def test_exact_to_double_precision_against_a_40_digit_series(z):
    """Within a few ulps of the exact exponential of the doubles' A h, growing with w h only as the
    rounding of the exponent w h itself does (relative eps w h in e^(-z w h))."""
    for w in OMEGAS[::2]:
        for h in (1e-6, 1e-4, 1e-3, 1e-2):
            err = _relative(_servo_expm(w, z, h), _taylor_expm(w, z, h), w)
            assert err < 8 * EPS * (1.0 + w * h), (w, z, h, err / EPS)


def test_determinant_is_the_exponential_of_the_trace():
    """Liouville: det expm(A h) = e^(-2 z w h), an identity none of the branches uses."""
    for w in OMEGAS:
        for z in ZETAS[::3]:
            for h in (1e-5, 1e-4, 1e-3):
                a, b, c, d = _servo_expm(w, z, h)
                scale = abs(a * d) + abs(b * c)  # the round-off of the difference itself
                assert a * d - b * c == pytest.approx(math.exp(-2 * z * w * h), abs=16 * EPS * scale)


def test_continuous_across_the_repeated_root():
    """The two branches meet at z = 1: one ulp either side moves no entry by more than round-off."""
    w, h = 2 * math.pi * 150.0, 1e-4
    at = np.array(_servo_expm(w, 1.0, h))
    for z in (math.nextafter(1.0, 0.0), math.nextafter(1.0, 2.0), 1 - 1e-12, 1 + 1e-12):
        assert np.max(np.abs(np.array(_servo_expm(w, z, h)) - at)) <= 1e-11 * np.max(np.abs(at)), z


def test_spool_transition_solves_the_second_order_servo():
    """The exact transition against the ODE itself: xs'' + 2 z w xs' + w^2 xs = w^2 target, by
    central differences of the transition over h."""
    w, z, target = 2 * math.pi * 150.0, 0.7, 1e-4
    spool = SpoolTransition(SERVO, w, z, 1e-3)
    h, dh = 2e-3, 1e-7
    xs, vs = spool.advance(0.0, 0.0, target, h)
    xp, vp = spool.advance(0.0, 0.0, target, h + dh)
    xm, vm = spool.advance(0.0, 0.0, target, h - dh)
    assert (xp - xm) / (2 * dh) == pytest.approx(vs, rel=1e-6)
    assert (vp - vm) / (2 * dh) == pytest.approx(w * w * (target - xs) - 2 * z * w * vs, rel=1e-6)
