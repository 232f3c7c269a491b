"""HydraulicActuator reference: the cylinder and servovalve ODEs written out and integrated by scipy.

A limb extending at a constant 0.02 m/s mid-stroke, the servovalve current stepped to +50 % of rated
at 10 ms and to -30 % at 60 ms, chambers starting at 10.65 MPa (init_mode 0). The equations (b2)-(b9)
without cavitation or relief (the pressures stay between them here, checked below), the orifice
root regularised as in the README, the spool a second-order servo; integrated by Radau at rtol 1e-10
between the input changes: none of `cylinder.py`, `valves.py` or the FMU's ROS2 integrator.

Tolerance: the FMU integrates the pressures by a two-stage Rosenbrock method (order 2) on
h_sub = 0.1 ms sub-steps and the spool exactly (matrix exponential). Measured largest differences:
415 Pa on p1 (range 1.8e7 Pa, 2e-5 relative), 258 Pa on p2, 1.7 N on F (range 8e4 N), 9e-9 m3/s on
the flows, 2e-14 m on xs (exact transition: round-off). Stated: 1.5e3 Pa, 6 N, 3e-8 m3/s, 1e-12 m,
about 3x the integrator's error and 1e-4 of each range, so a wrong term (a 1 % leak or area error
moves p by ~1e5 Pa) fails.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from fmus.hydraulics.actuator import ActuatorParams
from fmus.reference.case import Case

P = ActuatorParams()
L0, LDOT = P.b2 + 0.5 * P.b1, 0.02  # m, m/s
P1_0 = P2_0 = 10.65e6  # Pa
CURRENT = ((0.0, 0.0), (0.01, 0.5 * P.i_rated), (0.06, -0.3 * P.i_rated))  # (from time, current)


def _current(t: float) -> float:
    return [i for t0, i in CURRENT if t >= t0][-1]


def _inputs(t: float) -> dict[str, float]:
    return {"i": _current(t), "L": L0 + LDOT * t, "Ldot": LDOT}


CASE = Case(
    model="HydraulicActuator",
    h=1e-3,
    n_steps=120,
    parameters={"init_mode": 0, "p1_0": P1_0, "p2_0": P2_0},
    inputs=_inputs,
    tolerance={"p1": 1.5e3, "p2": 1.5e3, "F": 6.0, "F_meas": 6.0, "xs": 1e-12, "Q1": 3e-8, "Q2": 3e-8},
)


def _flows(p1: float, p2: float, xs: float) -> tuple[float, float]:
    x = min(max(xs, -P.x_max), P.x_max)
    da, db = (P.ps - p2, p1 - P.pr) if x >= 0 else (p2 - P.pr, P.ps - p1)
    root = lambda d: d / (d * d + P.dp_reg**2) ** 0.25  # noqa: E731
    return P.Ks * x * root(db), P.Ks * x * root(da)  # Q1 out of chamber 1, Q2 into chamber 2


def _rhs(t: float, y: np.ndarray, i: float) -> list[float]:
    p1, p2, xs, vs = y
    L = L0 + LDOT * t
    V1 = P.A1 * (P.b1 + P.b2 - L) + P.V01
    V2 = P.A2 * (L - P.b2) + P.V02
    Q1, Q2 = _flows(p1, p2, xs)
    leak = P.K1 * (p1 - p2)
    target = P.x_max * min(max(i / P.i_rated, -1.0), 1.0)
    return [P.beta / V1 * (-Q1 - leak + P.A1 * LDOT), P.beta / V2 * (Q2 + leak - P.A2 * LDOT),
            vs, P.omega_v**2 * (target - xs) - 2 * P.zeta_v * P.omega_v * vs]


def outputs(case: Case) -> dict[str, np.ndarray]:
    t = case.time
    y = np.array([P1_0, P2_0, 0.0, 0.0])
    states = [y]
    edges = [k for k in range(1, len(t)) if _current(float(t[k])) != _current(float(t[k - 1]))]
    bounds = [0, *edges, len(t) - 1]
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        sol = solve_ivp(_rhs, (t[a], t[b]), y, method="Radau", t_eval=t[a + 1:b + 1], rtol=1e-10,
                        atol=[1e-3, 1e-3, 1e-13, 1e-10], args=(_current(float(t[a])),))
        states += list(sol.y.T)
        y = sol.y[:, -1]
    S = np.array(states)
    p1, p2, xs = S[:, 0], S[:, 1], S[:, 2]
    assert min(p1.min(), p2.min()) > P.p_cav + P.dp_cav and max(p1.max(), p2.max()) < P.p_relief
    Q = np.array([_flows(a, b, c) for a, b, c in zip(p1, p2, xs, strict=True)])
    F = p2 * P.A2 - p1 * P.A1 - P.c * LDOT
    return {"F": F, "F_meas": F, "p1": p1, "p2": p2, "xs": xs, "Q2": Q[:, 1], "Q1": Q[:, 0]}
