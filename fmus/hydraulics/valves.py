"""Spool dynamics of the two valves (pure, scalar floats).

* Two-stage flow-control servovalve with spool feedback (rate scheme): the catalogue second-order
  approximation of current -> spool position (Merritt 1967, Hydraulic Control Systems, sec. 5.5;
  Moog Type 30 class: ~150 Hz at -90 deg phase, damping ~0.7),
      xs'' + 2 zeta_v omega_v xs' + omega_v^2 xs = omega_v^2 x_max sat(i / i_rated),
  i.e. rated current gives the maximum opening in steady state; the current is saturated at
  +-i_rated (amplifier limit).
* Proportional valve with electronic spool position control (force scheme): a first-order lag
      tau_v xs' + xs = sat(xs_cmd), sat = clip to +-x_max.

The flow area saturates at x_max (ports fully uncovered): the hydraulic opening is
`clip(xs, -x_max, x_max)` even when the second-order spool overshoots a little.

With the command held over a step (zero-order hold) both models are linear, so they are advanced
with their exact discrete transition (`SpoolTransition`): no step-size limit, no error.
"""

from __future__ import annotations

import math

SERVO = 1
PROPORTIONAL = 2
VALVE_TYPES = {SERVO: "two-stage servovalve", PROPORTIONAL: "proportional valve"}


def spool_target(valve_type: int, i: float, xs_cmd: float, x_max: float, i_rated: float) -> float:
    """Steady spool position (m) for the active command, after saturation."""
    if valve_type == SERVO:
        u = i / i_rated
        u = -1.0 if u < -1.0 else (1.0 if u > 1.0 else u)
        return x_max * u
    return -x_max if xs_cmd < -x_max else (x_max if xs_cmd > x_max else xs_cmd)


def opening(xs: float, x_max: float) -> float:
    """Hydraulic opening (m): the spool position clipped to the port width."""
    return -x_max if xs < -x_max else (x_max if xs > x_max else xs)


def spool_rates(
    valve_type: int, xs: float, vs: float, target: float, omega_v: float, zeta_v: float, tau_v: float
) -> tuple[float, float]:
    """(dxs/dt, dvs/dt). The proportional valve has no velocity state: its vs stays 0."""
    if valve_type == SERVO:
        return vs, omega_v * omega_v * (target - xs) - 2.0 * zeta_v * omega_v * vs
    return (target - xs) / tau_v, 0.0


def _sinc(x: float) -> float:
    """sin(x) / x (1 at 0; the series below 1e-4, where it is exact to double precision)."""
    return 1.0 - x * x / 6.0 * (1.0 - x * x / 20.0) if abs(x) < 1e-4 else math.sin(x) / x


def _decay_ratio(x: float) -> float:
    """(1 - e^(-2x)) / (2x) for x >= 0 (1 at 0; by expm1, so without cancellation near 0)."""
    return 1.0 - x * (1.0 - x * (2.0 / 3.0 - x / 3.0)) if x < 1e-5 else -math.expm1(-2.0 * x) / (2.0 * x)


def _servo_expm(w: float, z: float, h: float) -> tuple[float, float, float, float]:
    """expm(A h) of the servovalve's spool, A = [[0, 1], [-w^2, -2 z w]], row-major, in closed form.

    With mu = -z w (half the trace) and N = A - mu I = [[z w, 1], [-w^2, -z w]], N^2 = w^2 (z^2 - 1) I
    (Cayley-Hamilton), so expm(A h) = c I + s N with
        c = e^(mu h) cosh(d h),  s = e^(mu h) sinh(d h) / d,  d^2 = w^2 (z^2 - 1),
    i.e. [[c + z w s, s], [-w^2 s, c - z w s]]. Per case, each written without cancellation or overflow:
    * z <= 1 (complex pair, or the repeated root -w at z = 1): n = w sqrt((1 - z)(1 + z)) >= 0,
      c = e^(-z w h) cos(n h), s = h e^(-z w h) sinc(n h); at z = 1, c = e^(-w h), s = h e^(-w h).
    * z > 1 (two real roots l2 = -z w - d < l1 = w^2 / l2 < 0, l1 l2 = w^2 taken for l1 so that it
      does not cancel at large z): c = e^(l1 h) (1 + e^(-2 d h)) / 2,
      s = h e^(l1 h) (1 - e^(-2 d h)) / (2 d h), the last factor by expm1 (no cancellation as z -> 1+),
      and m11 = c - z w s rewritten as e^(l2 h) + l1 s (since d - z w = l1): at large z, c and z w s
      are nearly equal and their difference would lose digits.
    Both cases tend to the repeated root's form as z -> 1, continuously: sinc and the decay ratio are
    evaluated by their series near 0. Every exponent is <= 0, so nothing overflows."""
    wh = w * h
    if z <= 1.0:
        x = wh * math.sqrt((1.0 - z) * (1.0 + z))
        e = math.exp(-z * wh)
        c, s = e * math.cos(x), h * e * _sinc(x)
        zws = z * w * s
        return c + zws, s, -w * w * s, c - zws
    root = math.sqrt((z - 1.0) * (z + 1.0))  # d / w
    l1 = -w / (z + root)
    e1, q = math.exp(l1 * h), math.exp(-2.0 * wh * root)  # e^(l1 h), e^((l2 - l1) h)
    s = h * e1 * _decay_ratio(wh * root)
    return 0.5 * e1 * (1.0 + q) + z * w * s, s, -w * w * s, e1 * q + l1 * s


class SpoolTransition:
    """Exact zero-order-hold transition of the spool over a step `h` (cached per step size)."""

    def __init__(self, valve_type: int, omega_v: float, zeta_v: float, tau_v: float) -> None:
        self.valve_type = valve_type
        self.omega_v = omega_v
        self.zeta_v = zeta_v
        self.tau_v = tau_v
        self._cache: dict[float, tuple[float, float, float, float]] = {}

    def _matrix(self, h: float) -> tuple[float, float, float, float]:
        phi = self._cache.get(h)
        if phi is None:
            if self.valve_type == SERVO:
                w, z = self.omega_v, self.zeta_v
                phi = _servo_expm(w, z, h)
            else:
                phi = (math.exp(-h / self.tau_v), 0.0, 0.0, 0.0)
            if len(self._cache) > 16:
                self._cache.clear()
            self._cache[h] = phi
        return phi

    def advance(self, xs: float, vs: float, target: float, h: float) -> tuple[float, float]:
        """Spool (xs, vs) after `h` seconds with the target held constant."""
        a, b, c, d = self._matrix(h)
        e = xs - target
        if self.valve_type == SERVO:
            return target + a * e + b * vs, c * e + d * vs
        return target + a * e, 0.0
