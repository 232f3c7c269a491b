"""Pure hydraulic actuator model: analytic special cases, finite differences, conservation laws."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, fsolve

from fmus.common.errors import ModelError
from fmus.hydraulics.actuator import (
    PROPORTIONAL,
    SERVO,
    ActuatorInputs,
    ActuatorParams,
    ActuatorState,
    ActuatorStepper,
    derivatives,
    equilibrium_pressures,
    flows,
    force,
    initial_state,
    measured_force,
)
from fmus.hydraulics.cylinder import end_stop_force, pressure_rates, signed_sqrt

P = ActuatorParams()
L_MID = 1.4


def run(params: ActuatorParams, state: ActuatorState, inputs: ActuatorInputs, h: float, n: int):
    """Advance n steps of h with the FMU's integrator, L moving with the held Ldot."""
    stepper = ActuatorStepper(params)
    out = [state]
    L = inputs.L
    for _ in range(n):
        state = stepper.advance(state, replace(inputs, L=L), h)
        L += inputs.Ldot * h
        out.append(state)
    return out


# ----------------------------------------------------------------------------- building blocks
def test_signed_sqrt_is_odd_with_sqrt_asymptote_and_finite_slope():
    d = 1.0e4
    for x in (1.0, 3.0e3, 1.0e5, 2.0e7):
        assert signed_sqrt(-x, d) == -signed_sqrt(x, d)
    x = 1.0e7
    assert signed_sqrt(x, d) == pytest.approx(math.sqrt(x), rel=d**2 / (4 * x**2) * 1.01 + 1e-15)
    eps = 1e-3
    assert (signed_sqrt(eps, d) - signed_sqrt(-eps, d)) / (2 * eps) == pytest.approx(
        1 / math.sqrt(d), rel=1e-9
    )


@pytest.mark.parametrize("x_open", [3.0e-4, -2.0e-4, 0.0])
@pytest.mark.parametrize(
    ("p1", "p2", "L", "Ldot"),
    [
        (12.0e6, 8.0e6, 1.4, 0.1),
        (0.4e6, 20.0e6, 1.1, -0.3),
        (21.0e6 + 3.0e3, 0.3e6 - 2.0e3, 1.7, 0.2),  # drops inside the regularisation band
        (3.0e4, 6.0e4, 1.4, 0.5),  # both chambers cavitating (draining)
        (27.0e6, 26.0e6, 1.4, -0.1),  # both chambers relieving
    ],
)
def test_pressure_jacobian_matches_central_differences(p1, p2, L, Ldot, x_open):
    k = P.k
    _, _, j11, j12, j21, j22 = pressure_rates(p1, p2, x_open, L, Ldot, k, True)
    e = 1.0  # Pa
    num = []
    for dp in ((e, 0.0), (0.0, e)):
        fp = pressure_rates(p1 + dp[0], p2 + dp[1], x_open, L, Ldot, k)
        fm = pressure_rates(p1 - dp[0], p2 - dp[1], x_open, L, Ldot, k)
        num.append([(fp[0] - fm[0]) / (2 * e), (fp[1] - fm[1]) / (2 * e)])
    # num[c][r] = d f_r / d p_c
    assert j11 == pytest.approx(num[0][0], rel=1e-5, abs=1e-6)
    assert j21 == pytest.approx(num[0][1], rel=1e-5, abs=1e-6)
    assert j12 == pytest.approx(num[1][0], rel=1e-5, abs=1e-6)
    assert j22 == pytest.approx(num[1][1], rel=1e-5, abs=1e-6)


def test_rates_match_hand_written_volume_balances():
    """(b6)-(b9) written out by hand with sqrt (drops >> dp_reg), both spool directions."""
    p1, p2, L, Ldot = 9.0e6, 11.0e6, 1.3, 0.07
    V2 = P.A2 * (L - P.b2) + P.V02
    V1 = P.A1 * (P.b1 + P.b2 - L) + P.V01
    leak = P.K1 * (p1 - p2)
    rel = 1e-6
    x = 2.0e-4
    s = derivatives(ActuatorState(p1, p2, x, 0.0), ActuatorInputs(0.0, x, L, Ldot), P)
    assert s.dp2 == pytest.approx(
        P.beta / V2 * (P.Ks * x * math.sqrt(P.ps - p2) - Ldot * P.A2 + leak), rel=rel
    )
    assert s.dp1 == pytest.approx(
        P.beta / V1 * (-P.Ks * x * math.sqrt(p1 - P.pr) + Ldot * P.A1 - leak), rel=rel
    )
    x = -2.0e-4
    s = derivatives(ActuatorState(p1, p2, x, 0.0), ActuatorInputs(0.0, x, L, Ldot), P)
    assert s.dp2 == pytest.approx(
        P.beta / V2 * (-P.Ks * -x * math.sqrt(p2 - P.pr) - Ldot * P.A2 + leak), rel=rel
    )
    assert s.dp1 == pytest.approx(
        P.beta / V1 * (P.Ks * -x * math.sqrt(P.ps - p1) + Ldot * P.A1 - leak), rel=rel
    )


def test_force_is_b10_plus_end_stops():
    s = ActuatorState(7.0e6, 9.0e6)
    assert force(s, 1.4, 0.2, P) == pytest.approx(9.0e6 * P.A2 - 7.0e6 * P.A1 - P.c * 0.2, rel=1e-14)
    # a load cell (default) reports the whole force; pressure transducers the chambers' share only
    assert measured_force(s, 1.4, 0.2, P) == force(s, 1.4, 0.2, P)
    transducers = dataclasses.replace(P, force_sensor=2)
    assert measured_force(s, 1.4, 0.2, transducers) == pytest.approx(9.0e6 * P.A2 - 7.0e6 * P.A1, rel=1e-14)
    # 1 mm beyond either end: spring pushes back; approaching the stop, the damper adds to it
    assert end_stop_force(P.b2 - 1e-3, 0.0, P.b1, P.b2, P.k_stop, P.c_stop) == pytest.approx(P.k_stop * 1e-3)
    assert end_stop_force(P.L_max + 1e-3, 0.0, P.b1, P.b2, P.k_stop, P.c_stop) == pytest.approx(
        -P.k_stop * 1e-3
    )
    assert end_stop_force(P.b2 - 1e-3, -0.1, P.b1, P.b2, P.k_stop, P.c_stop) == pytest.approx(
        P.k_stop * 1e-3 + P.c_stop * 0.1
    )
    # leaving the stop fast: the damper would pull, the stop only pushes
    assert end_stop_force(P.b2 - 1e-4, 1.0, P.b1, P.b2, P.k_stop, P.c_stop) == 0.0
    assert end_stop_force(1.4, -3.0, P.b1, P.b2, P.k_stop, P.c_stop) == 0.0


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("A1", 0.0),
        ("A2", -1e-3),
        ("beta", 0.0),
        ("b1", 0.0),
        ("b1", -0.1),
        ("V02", 0.0),
        ("Ks", 0.0),
        ("x_max", -1.0),
        ("K1", -1e-13),
        ("tau_v", 0.0),
        ("omega_v", 0.0),
        ("valve_type", 3),
        ("beta", float("nan")),
        ("ps", 1.0e5),
        ("h_sub", 0.0),
        ("p_relief", 1.0e5),
    ],
)
def test_bad_parameters_raise_model_error_naming_them(name, value):
    with pytest.raises(ModelError, match=rf"\b{name}\b"):
        ActuatorParams(**{name: value})


@pytest.mark.parametrize("L", [P.b2 - 1e-6, P.L_max + 1e-6, float("nan")])
def test_initial_length_outside_stroke_is_an_error(L):
    with pytest.raises(ModelError, match=r"\bL\b.*stroke"):
        initial_state(P, L)


def test_nan_input_is_an_error_naming_the_input():
    s = initial_state(P, L_MID)
    with pytest.raises(ModelError, match="input Ldot"):
        ActuatorStepper(P).advance(s, ActuatorInputs(L=L_MID, Ldot=float("nan")), 1e-3)
    with pytest.raises(ModelError, match="input i"):
        ActuatorStepper(P).advance(s, ActuatorInputs(i=float("inf"), L=L_MID), 1e-3)


def test_bad_initial_conditions():
    with pytest.raises(ModelError, match="p2_0"):
        initial_state(P, L_MID, 0, 1.0e6, -1.0)
    with pytest.raises(ModelError, match="F_hold"):
        initial_state(P, L_MID, 1, F_hold=1.0e6)
    with pytest.raises(ModelError, match="init_mode"):
        initial_state(P, L_MID, 3)


# ----------------------------------------------------------------------------- initialisation
@pytest.mark.parametrize("F_hold", [0.0, 2.0e3, -15.0e3, 60.0e3])
def test_equilibrium_holds_the_force_with_equal_land_drops(F_hold):
    s = initial_state(P, 1.25, 1, F_hold=F_hold)
    assert force(s, 1.25, 0.0, P) == pytest.approx(F_hold, abs=1e-6)
    assert P.ps - s.p2 == pytest.approx(s.p1 - P.pr, rel=1e-12)
    assert P.pr <= s.p1 <= P.ps and P.pr <= s.p2 <= P.ps
    assert (s.xs, s.vs) == (0.0, 0.0)
    p1, p2 = equilibrium_pressures(F_hold, P)
    assert (p1, p2) == (s.p1, s.p2)


# ----------------------------------------------------------------------------- checks vs analytic answers
@pytest.mark.parametrize(("K1", "x0"), [(P.K1, 2.5e-4), (1.0e-11, 5.0e-5)])
def test_blocked_piston_initial_rise_and_analytic_steady_state(K1, x0):
    """Valve opened at x0 (spool held there), Ldot = 0: dp2/dt(0) = beta Q / V2, then the steady
    state where supply -> 2 -> (leakage) -> 1 -> return carry one flow q = K1 (p2 - p1)."""
    params = replace(P, K1=K1, valve_type=PROPORTIONAL)
    pm = 0.5 * (P.ps + P.pr)
    s0 = ActuatorState(pm, pm, x0, 0.0)
    inputs = ActuatorInputs(xs_cmd=x0, L=L_MID)
    _, V2 = params.volumes(L_MID)
    rise = params.beta * params.Ks * x0 * math.sqrt(params.ps - pm) / V2
    h = 1e-6
    s1 = ActuatorStepper(params).advance(s0, inputs, h)
    assert (s1.p2 - pm) / h == pytest.approx(rise, rel=1e-3)
    # analytic steady state: ps - p2 = p1 - pr = delta, Ks x0 g(delta) = K1 (ps - pr - 2 delta)
    dp = params.ps - params.pr
    if K1 > 1e-12:  # sqrt regime: closed form quadratic in sqrt(delta)
        a = params.Ks * x0
        root = (-a + math.sqrt(a * a + 8 * K1 * K1 * dp)) / (4 * K1)
        delta = root * root
        assert delta > 100 * params.dp_reg
    else:  # delta falls inside the regularisation band: solve the regularised orifice equation
        delta = brentq(
            lambda d: params.Ks * x0 * signed_sqrt(d, params.dp_reg) - K1 * (dp - 2 * d), 0.0, dp / 2
        )
    states = run(params, s0, inputs, 1e-3, 3000)
    end = states[-1]
    assert end.p2 == pytest.approx(params.ps - delta, rel=1e-6, abs=1e-3)
    assert end.p1 == pytest.approx(params.pr + delta, rel=1e-6, abs=1e-3)


def test_closed_valve_leakage_relaxation_time_constant():
    """xs = 0, Ldot = 0: p1 - p2 decays with tau = 1 / (beta K1 (1/V1 + 1/V2)); V1 p1 + V2 p2 is
    conserved (oil mass with a constant bulk modulus)."""
    s0 = ActuatorState(15.0e6, 5.0e6)
    V1, V2 = P.volumes(L_MID)
    tau = 1.0 / (P.beta * P.K1 * (1 / V1 + 1 / V2))
    h, n = 1e-3, 4000
    states = run(P, s0, ActuatorInputs(L=L_MID), h, n)
    for j in (500, 2000, 4000):
        s = states[j]
        assert s.p1 - s.p2 == pytest.approx(10.0e6 * math.exp(-j * h / tau), rel=1e-6)
        assert V1 * s.p1 + V2 * s.p2 == pytest.approx(V1 * 15.0e6 + V2 * 5.0e6, rel=1e-12)


@pytest.mark.parametrize(("x0", "v"), [(2.5e-4, 0.1), (-2.5e-4, -0.1), (4.0e-4, 0.05)])
@pytest.mark.parametrize("K1", [0.0, P.K1])
def test_constant_velocity_steady_flow_matches_orifice_equation(x0, v, K1):
    """Open valve, piston moving at v: the pressures settle where the orifice flows carry the
    displaced volumes, Ks x sqrt(ps - p2) + K1 (p1 - p2) = A2 v etc."""
    params = replace(P, K1=K1, valve_type=PROPORTIONAL)
    L0 = 1.15 if v > 0 else 1.65
    s0 = initial_state(params, L0)
    s0 = replace(s0, xs=x0)
    a = params.Ks * abs(x0)
    if x0 > 0:  # supply -> 2, 1 -> return

        def eqs(p):
            p1, p2 = p
            leak = K1 * (p1 - p2)
            return [
                a * math.sqrt(params.ps - p2) + leak - params.A2 * v,
                a * math.sqrt(p1 - params.pr) + leak - params.A1 * v,
            ]
    else:  # 2 -> return, supply -> 1

        def eqs(p):
            p1, p2 = p
            leak = K1 * (p1 - p2)
            return [
                -a * math.sqrt(p2 - params.pr) + leak - params.A2 * v,
                -a * math.sqrt(params.ps - p1) + leak - params.A1 * v,
            ]

    # closed form without leakage (the start of the solver with leakage)
    if x0 > 0:
        p1_ref, p2_ref = params.pr + (params.A1 * v / a) ** 2, params.ps - (params.A2 * v / a) ** 2
    else:
        p1_ref, p2_ref = params.ps - (params.A1 * v / a) ** 2, params.pr + (params.A2 * v / a) ** 2
    if K1 > 0.0:
        p1_ref, p2_ref = fsolve(eqs, [p1_ref, p2_ref], xtol=1e-13)
        assert np.allclose(eqs([p1_ref, p2_ref]), 0.0, atol=1e-14)
    states = run(params, s0, ActuatorInputs(xs_cmd=x0, L=L0, Ldot=v), 1e-3, 800)
    end = states[-1]
    # the regularised root g(d) ~ sqrt(d) (1 - dp_reg^2 / (4 d^2)) moves a land drop d by
    # dp_reg^2 / (2 d): the only expected deviation from the exact orifice equation
    drops = (p1_ref - params.pr, params.ps - p2_ref) if x0 > 0 else (params.ps - p1_ref, p2_ref - params.pr)
    for got, ref, drop in ((end.p1, p1_ref, drops[0]), (end.p2, p2_ref, drops[1])):
        assert got == pytest.approx(ref, rel=1e-5, abs=0.6 * params.dp_reg**2 / drop)
    Q1, Q2 = flows(end, params)
    leak = K1 * (end.p1 - end.p2)
    assert Q2 + leak == pytest.approx(params.A2 * v, rel=1e-4)
    assert Q1 + leak == pytest.approx(params.A1 * v, rel=1e-4)


# ----------------------------------------------------------------------------- cylinder + mass
M = 50.0  # kg: mass driven by the limb (a share of the top member)


def _mass_rhs(params: ActuatorParams):
    def rhs(t, y):
        L, Ldot, p1, p2 = y
        s = ActuatorState(p1, p2, 0.0, 0.0)
        r = derivatives(s, ActuatorInputs(L=L, Ldot=Ldot), params)
        return [Ldot, force(s, L, Ldot, params) / M, r.dp1, r.dp2]

    return rhs


def _fluid_energy(V: float, V0: float, p0: float, beta: float) -> float:
    """Energy stored in a sealed chamber compressed from V0 (where p = p0) to V, constant beta:
    p(V) = p0 - beta ln(V / V0), E = -int_V0^V p dV'."""
    return -p0 * (V - V0) + beta * (V * math.log(V / V0) - V + V0)


def _crossing_period(t: np.ndarray, y: np.ndarray) -> float:
    idx = np.nonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))[0]
    tc = t[idx] - y[idx] * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])
    return float(np.mean(np.diff(tc)))


@pytest.mark.parametrize("L0", [1.15, 1.4, 1.7])
def test_mass_oscillates_at_hydraulic_natural_frequency(L0):
    """Valve closed, no leakage or damping: omega_h = sqrt(beta (A2^2/V2 + A1^2/V1) / M)."""
    params = replace(P, K1=0.0, c=0.0)
    s0 = initial_state(params, L0)
    omega_h = math.sqrt(params.hydraulic_stiffness(L0) / M)
    T = 2 * math.pi / omega_h
    t_eval = np.linspace(0.0, 10 * T, 4001)
    sol = solve_ivp(
        _mass_rhs(params),
        (0.0, 10 * T),
        [L0, 1e-3, s0.p1, s0.p2],
        method="DOP853",
        rtol=1e-10,
        atol=[1e-12, 1e-12, 1e-4, 1e-4],
        t_eval=t_eval,
    )
    period = _crossing_period(sol.t, sol.y[1])
    assert 2 * math.pi / period == pytest.approx(omega_h, rel=2e-3)
    # and the FMU integrator in a co-simulation loop with the mass (h = 1e-5)
    stepper, s, L, v, h = ActuatorStepper(params), s0, L0, 1e-3, 1e-5
    vs = [v]
    for _ in range(int(5 * T / h)):
        s = stepper.advance(s, ActuatorInputs(L=L, Ldot=v), h)
        L += v * h
        v += force(s, L, v, params) / M * h  # semi-implicit (symplectic) Euler on the mass
        vs.append(v)
    period = _crossing_period(np.arange(len(vs)) * h, np.array(vs))
    assert 2 * math.pi / period == pytest.approx(omega_h, rel=0.02)


def test_cylinder_plus_mass_conserves_energy():
    """Valve closed, K1 = c = 0: kinetic energy + oil compression energy is constant (large
    amplitude: nonlinear). A wrong sign in a volume balance or the force breaks this."""
    params = replace(P, K1=0.0, c=0.0)
    L0, v0 = 1.3, 0.2
    s0 = initial_state(params, L0, 0, 9.0e6, 7.0e6)  # unequal: the mass is also pushed
    V1_0, V2_0 = params.volumes(L0)

    def energy(L, Ldot, p1, p2):
        V1, V2 = params.volumes(L)
        return (
            0.5 * M * Ldot**2
            + _fluid_energy(V1, V1_0, s0.p1, params.beta)
            + _fluid_energy(V2, V2_0, s0.p2, params.beta)
        )

    T = 2 * math.pi / math.sqrt(params.hydraulic_stiffness(L0) / M)
    sol = solve_ivp(
        _mass_rhs(params),
        (0.0, 8 * T),
        [L0, v0, s0.p1, s0.p2],
        method="DOP853",
        rtol=1e-12,
        atol=[1e-14, 1e-14, 1e-6, 1e-6],
        dense_output=True,
    )
    E0 = energy(L0, v0, s0.p1, s0.p2)
    swing = 0.5 * M * v0**2
    E = [energy(*sol.sol(t)) for t in np.linspace(0, 8 * T, 200)]
    assert max(abs(e - E0) for e in E) < 1e-7 * swing
    # the stroke moved by a sizeable fraction of a mm: a nonlinear, not a trivial, check
    assert np.ptp(sol.sol(np.linspace(0, T, 100))[0]) > 5e-4


# ----------------------------------------------------------------------------- cavitation / above supply
def test_cavitation_floor_and_reverse_flow_above_supply():
    """Piston pulled out fast with the valve closed: chamber 2 drains to p_cav but not below;
    chamber 1 is squeezed far above supply, and with the valve open it flows back to supply."""
    s0 = initial_state(P, 1.2)
    states = run(P, s0, ActuatorInputs(L=1.2, Ldot=0.5), 1e-3, 50)
    p2 = np.array([s.p2 for s in states])
    assert p2.min() >= P.p_cav
    assert p2[-1] < P.p_cav + 0.1 * P.dp_cav
    assert max(s.p1 for s in states) > P.ps
    hot = ActuatorState(P.ps + 5.0e6, P.ps + 5.0e6, -2.0e-4, 0.0)  # x < 0: supply -> chamber 1
    Q1, Q2 = flows(hot, P)
    assert Q1 > 0.0  # chamber 1 above supply: flow leaves chamber 1 back into the supply line
    assert Q2 < 0.0  # chamber 2 drains to return
    r = derivatives(hot, ActuatorInputs(i=-0.5 * P.i_rated, L=1.4), P)
    assert r.dp1 < 0.0


def test_end_stop_and_relief_valve_keep_the_pressures_physical():
    """Driven 5 mm into the lower stop at 0.5 m/s with the valve closed: the trapped cap chamber
    is squeezed above supply, its relief valve caps it near p_relief + A2 v / K_relief; once the
    piston rests on the stop the chamber volume stops changing and the stop pushes back."""
    s0 = initial_state(P, P.b2 + 0.02)
    v = -0.5
    states = run(P, s0, ActuatorInputs(L=P.b2 + 0.02, Ldot=v), 1e-4, 500)
    assert all(math.isfinite(s.p1) and math.isfinite(s.p2) for s in states)
    p2_max = max(s.p2 for s in states)
    assert P.ps < p2_max < P.p_relief + 1.05 * P.A2 * abs(v) / P.K_relief
    end = states[-1]
    assert P.volumes(P.b2 - 0.005) == pytest.approx((P.A1 * P.b1 + P.V01, P.V02))
    assert force(end, P.b2 - 0.005, v, P) > P.k_stop * 0.005  # the stop dominates and pushes back
    # on the stop the piston rate no longer enters the volume balance
    on_stop = derivatives(end, ActuatorInputs(L=P.b2 - 0.005, Ldot=v), P)
    at_rest = derivatives(end, ActuatorInputs(L=P.b2 - 0.005, Ldot=0.0), P)
    assert (on_stop.dp1, on_stop.dp2) == (at_rest.dp1, at_rest.dp2)


def test_relief_valve_relaxes_a_trapped_chamber_with_its_time_constant():
    """Valve closed, no leakage, at rest, p2 above the relief setting: p2 - p_relief decays with
    tau = V2 / (beta K_relief); chamber 1 (below the setting) does not move. The integrator's
    error shrinks 4x per halved step (ROS2 is second order)."""
    params = replace(P, K1=0.0)
    _, V2 = params.volumes(L_MID)
    tau = V2 / (params.beta * params.K_relief)
    errors = []
    for h in (2e-5, 1e-5):
        states = run(
            replace(params, h_sub=h),
            ActuatorState(10.0e6, 30.0e6),
            ActuatorInputs(L=L_MID),
            h,
            round(2e-3 / h),
        )
        assert all(s.p1 == 10.0e6 for s in states)
        errors.append(abs((states[-1].p2 - params.p_relief) / (5.0e6 * math.exp(-2e-3 / tau)) - 1))
    assert errors[1] < 2e-4
    assert 3.5 < errors[0] / errors[1] < 4.5


# ----------------------------------------------------------------------------- valves
def _second_order_step(t: float, gain: float, w: float, z: float) -> float:
    wd = w * math.sqrt(1 - z * z)
    return gain * (
        1 - math.exp(-z * w * t) * (math.cos(wd * t) + z / math.sqrt(1 - z * z) * math.sin(wd * t))
    )


@pytest.mark.parametrize("h", [1e-4, 1e-3])
def test_servovalve_step_response_is_the_analytic_second_order(h):
    params = replace(P, valve_type=SERVO)
    i = 0.5 * params.i_rated
    gain = params.x_max * 0.5
    states = run(params, initial_state(params, L_MID), ActuatorInputs(i=i, L=L_MID), h, int(0.02 / h))
    for j, s in enumerate(states):
        assert s.xs == pytest.approx(
            _second_order_step(j * h, gain, params.omega_v, params.zeta_v), abs=1e-12 * gain
        )
    # overshoot and peak time
    w, z = params.omega_v, params.zeta_v
    tp = math.pi / (w * math.sqrt(1 - z * z))
    peak = ActuatorStepper(params).advance(initial_state(params, L_MID), ActuatorInputs(i=i, L=L_MID), tp).xs
    assert peak / gain - 1 == pytest.approx(math.exp(-math.pi * z / math.sqrt(1 - z * z)), rel=1e-9)
    # saturation: 3x rated current gives the rated steady opening
    s = run(params, initial_state(params, L_MID), ActuatorInputs(i=3 * params.i_rated, L=L_MID), 1e-3, 50)[-1]
    assert s.xs == pytest.approx(params.x_max, rel=1e-9)


@pytest.mark.parametrize("h", [1e-4, 1e-3])
def test_proportional_valve_step_response_is_the_analytic_first_order(h):
    params = replace(P, valve_type=PROPORTIONAL)
    cmd = 3.0e-4
    states = run(params, initial_state(params, L_MID), ActuatorInputs(xs_cmd=cmd, L=L_MID), h, int(0.015 / h))
    for j, s in enumerate(states):
        assert s.xs == pytest.approx(cmd * (1 - math.exp(-j * h / params.tau_v)), abs=1e-12 * cmd)
        assert s.vs == 0.0
    at_tau = ActuatorStepper(params).advance(
        initial_state(params, L_MID), ActuatorInputs(xs_cmd=cmd, L=L_MID), params.tau_v
    )
    assert at_tau.xs / cmd == pytest.approx(1 - math.exp(-1), rel=1e-12)
    s = run(params, initial_state(params, L_MID), ActuatorInputs(xs_cmd=-1.0, L=L_MID), 1e-3, 50)[-1]
    assert s.xs == pytest.approx(-params.x_max, rel=1e-9)


def test_derivatives_of_spool_match_the_model_odes():
    s = ActuatorState(1e7, 1e7, 1.0e-4, 0.3)
    r = derivatives(s, ActuatorInputs(i=0.4 * P.i_rated, L=L_MID), P)
    w, z = P.omega_v, P.zeta_v
    assert r.dxs == 0.3
    assert r.dvs == pytest.approx(w * w * (0.4 * P.x_max - 1.0e-4) - 2 * z * w * 0.3, rel=1e-14)
    pp = replace(P, valve_type=PROPORTIONAL)
    r = derivatives(s, ActuatorInputs(xs_cmd=2.0e-4, L=L_MID), pp)
    assert r.dxs == pytest.approx((2.0e-4 - 1.0e-4) / pp.tau_v, rel=1e-14)
    assert r.dvs == 0.0
