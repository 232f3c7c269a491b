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


def _servo_expm(w: float, z: float, h: float) -> tuple[float, float, float, float]:
    """expm(A h) of the servovalve's spool, A = [[0, 1], [-w^2, -2 z w]], row-major (scipy imported
    here, on the servovalve's first step, not with the module)."""
    import numpy as np
    from scipy.linalg import expm

    m = expm(np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]]) * h)
    return float(m[0, 0]), float(m[0, 1]), float(m[1, 0]), float(m[1, 1])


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
