"""HydraulicActuator FMU class in process, driven through its FMI-like methods."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from fmus.common.errors import ModelError
from fmus.hydraulics.actuator import ActuatorParams
from fmus.hydraulics.cylinder import signed_sqrt
from fmus.hydraulics.hydraulic_actuator_fmu import HydraulicActuator
from fmus.hydraulics.table import VARIABLES

P = ActuatorParams()
OUTPUTS = ("F", "F_meas", "p1", "p2", "xs", "Q1", "Q2")


def _vr(slave: HydraulicActuator, name: str) -> int:
    return next(vr for vr, var in slave.vars.items() if var.name == name)


def make(**start: float | int) -> HydraulicActuator:
    """Instantiate, set parameters and initial inputs through set_real/set_integer, initialise."""
    slave = HydraulicActuator(instance_name="limb1")
    slave.enter_initialization_mode()
    for name, value in start.items():
        if isinstance(value, int) and not isinstance(value, bool):
            slave.set_integer([_vr(slave, name)], [value])
        else:
            slave.set_real([_vr(slave, name)], [float(value)])
    slave.exit_initialization_mode()
    return slave


def set_inputs(slave: HydraulicActuator, **inputs: float) -> None:
    slave.set_real([_vr(slave, k) for k in inputs], [float(v) for v in inputs.values()])


def get(slave: HydraulicActuator, *names: str) -> list[float]:
    return slave.get_real([_vr(slave, k) for k in names])


# ----------------------------------------------------------------------------- interface
def test_declared_interface_is_the_contract():
    by_name = {v.name: v for v in VARIABLES}
    for name in ("i", "xs_cmd", "L", "Ldot"):
        assert by_name[name].causality == "input"
    for name in OUTPUTS:
        assert by_name[name].causality == "output"
    assert by_name["valve_type"].type == "Integer" and by_name["init_mode"].type == "Integer"
    assert set(by_name["F"].depends_on) == {"L", "Ldot"}
    assert set(by_name["F_meas"].depends_on) == {"L", "Ldot"}  # the load cell sees friction and stops
    assert all(not by_name[n].depends_on for n in OUTPUTS if n not in ("F", "F_meas"))
    assert all(v.unit for v in VARIABLES if v.type == "Real")


def test_equilibrium_start_holds_the_force_at_the_initial_length():
    slave = make(F_hold=1500.0, L=1.25)
    f, f_meas, p1, p2, xs, Q1, Q2 = get(slave, *OUTPUTS)  # lower case: ruff reads F as a constant
    assert f == pytest.approx(1500.0, abs=1e-6)
    assert f_meas == pytest.approx(1500.0, abs=1e-6)
    assert P.ps - p2 == pytest.approx(p1 - P.pr, rel=1e-12)
    assert xs == 0.0 and Q1 == 0.0 and Q2 == 0.0


def test_given_pressures_start():
    slave = make(init_mode=0, p1_0=4.0e6, p2_0=6.0e6)
    assert get(slave, "p1", "p2", "F") == pytest.approx([4.0e6, 6.0e6, 6.0e6 * P.A2 - 4.0e6 * P.A1])


def test_outputs_readable_during_initialisation_follow_the_parameters():
    slave = HydraulicActuator(instance_name="limb1")
    slave.enter_initialization_mode()
    slave.set_real([_vr(slave, "F_hold")], [800.0])
    assert get(slave, "F")[0] == pytest.approx(800.0, abs=1e-6)
    slave.set_real([_vr(slave, "F_hold")], [-900.0])
    assert get(slave, "F")[0] == pytest.approx(-900.0, abs=1e-6)
    slave.exit_initialization_mode()


# ----------------------------------------------------------------------------- errors
@pytest.mark.parametrize(("name", "value"), [("A1", 0.0), ("A2", -1.0), ("beta", 0.0), ("b1", 0.0)])
def test_bad_parameter_is_reported_by_name(name, value):
    slave = HydraulicActuator(instance_name="limb1")
    slave.enter_initialization_mode()
    slave.set_real([_vr(slave, name)], [value])
    with pytest.raises(ModelError, match=rf"initialisation failed: .*\b{name}\b"):
        slave.exit_initialization_mode()  # the detecting call raises: fmi2Error
    with pytest.raises(ModelError, match=rf"\b{name}\b"):
        slave.do_step(0.0, 1e-3)  # a host that steps anyway gets the same error


def test_initial_length_outside_stroke_is_reported():
    slave = HydraulicActuator(instance_name="limb1")
    slave.enter_initialization_mode()
    slave.set_real([_vr(slave, "L")], [P.b2 - 0.01])
    with pytest.raises(ModelError, match="stroke"):
        get(slave, "F")  # outputs read in initialisation mode run the set-up, which raises


def test_nan_input_fails_the_step_with_the_input_named():
    slave = make()
    set_inputs(slave, Ldot=float("nan"))
    assert slave.do_step(0.0, 1e-3) is False
    assert any("Ldot" in m.msg and "limb1" in m.msg for m in slave.log_queue)


# ----------------------------------------------------------------------------- behaviour
def test_force_output_follows_its_direct_inputs_after_a_step():
    """F depends directly on L and Ldot (declared): a master that sets them after doStep and reads
    F must see the new values; the state-only outputs must not move."""
    slave = make()
    set_inputs(slave, Ldot=0.05)
    assert slave.do_step(0.0, 1e-3)
    before = dict(zip(OUTPUTS, get(slave, *OUTPUTS), strict=True))
    set_inputs(slave, Ldot=0.15)
    after = dict(zip(OUTPUTS, get(slave, *OUTPUTS), strict=True))
    assert after["F"] - before["F"] == pytest.approx(-P.c * 0.10, rel=1e-9)
    assert after["F_meas"] == after["F"]  # the default sensor: a load cell in the rod
    assert all(after[k] == before[k] for k in OUTPUTS if k not in ("F", "F_meas"))
    pressure_force = after["F"] + P.c * 0.15  # p2 A2 - p1 A1: friction taken out again
    set_inputs(slave, L=P.b2 - 1e-3, Ldot=0.0)  # into the lower stop: the stop pushes at once
    assert get(slave, "F")[0] - pressure_force == pytest.approx(P.k_stop * 1e-3, rel=1e-9)


def test_valve_type_selects_the_active_command():
    servo = make(valve_type=1)
    prop = make(valve_type=2)
    for slave in (servo, prop):
        set_inputs(slave, i=0.5 * P.i_rated, xs_cmd=-2.0e-4)
        for k in range(30):
            slave.do_step(k * 1e-3, 1e-3)
    assert get(servo, "xs")[0] == pytest.approx(0.5 * P.x_max, rel=1e-6)
    assert get(prop, "xs")[0] == pytest.approx(-2.0e-4, rel=1e-6)


def test_blocked_piston_valve_step_pressure_rate_matches_the_declared_flows():
    """Servovalve stepped to 60 % rated current, Ldot = 0: at every step the pressure change of the
    fed chamber equals beta Q / V integrated over the step (trapezoid of the output flow, plus
    leakage), then p2 settles at ps - delta (orifice and leakage balance, delta ~ dp_reg)."""
    slave = make()
    _, V2 = P.volumes(P.b2 + 0.5 * P.b1)
    h = 1e-5
    set_inputs(slave, i=0.6 * P.i_rated)
    rows = [get(slave, "p1", "p2", "Q2")]
    for k in range(800):
        assert slave.do_step(k * h, h)
        rows.append(get(slave, "p1", "p2", "Q2"))
    r = np.array(rows)
    inflow = r[:, 2] + P.K1 * (r[:, 0] - r[:, 1])
    dp2 = np.diff(r[:, 1])
    predicted = P.beta / V2 * 0.5 * (inflow[1:] + inflow[:-1]) * h
    moving = np.abs(predicted) > 1e3  # Pa per step: while the pressure actually moves
    assert moving.sum() > 100
    assert np.allclose(dp2[moving], predicted[moving], rtol=2e-3)
    for k in range(300):  # the fill takes ~2 sqrt(ps - p2) V2 / (beta Ks xs) ~ 60 ms
        assert slave.do_step(800 * h + k * 1e-3, 1e-3)
    # steady: one flow q = Ks x g(delta) = K1 (p2 - p1) through supply -> 2 -> leak -> 1 -> return
    x, dp = 0.6 * P.x_max, P.ps - P.pr
    delta = brentq(lambda d: P.Ks * x * signed_sqrt(d, P.dp_reg) - P.K1 * (dp - 2 * d), 0.0, dp / 2)
    p1, p2 = get(slave, "p1", "p2")
    assert p2 == pytest.approx(P.ps - delta, rel=1e-9)
    assert p1 == pytest.approx(P.pr + delta, rel=1e-9)


def _cosim_with_mass(slave: HydraulicActuator, M: float, L0: float, v0: float, h: float, n: int):
    """Co-simulate the actuator with a point mass (semi-implicit Euler, F fed through at once)."""
    L, v = L0, v0
    out = []
    for k in range(n):
        set_inputs(slave, L=L, Ldot=v)
        assert slave.do_step(k * h, h)
        L += h * v
        set_inputs(slave, L=L, Ldot=v)
        F, p1, p2 = get(slave, "F", "p1", "p2")
        v += h * F / M
        out.append((L, v, p1, p2))
    return np.array(out)


def test_cosimulated_mass_oscillates_at_the_hydraulic_natural_frequency():
    M, L0 = 50.0, 1.3
    slave = make(K1=0.0, c=0.0, L=L0)
    omega_h = math.sqrt(P.hydraulic_stiffness(L0) / M)
    h = 1e-4
    n = int(8 * 2 * math.pi / omega_h / h)
    v = _cosim_with_mass(slave, M, L0, 1e-3, h, n)[:, 1]
    idx = np.nonzero((v[:-1] < 0) & (v[1:] >= 0))[0]
    tc = (idx - v[idx] / (v[idx + 1] - v[idx])) * h
    omega = 2 * math.pi / np.mean(np.diff(tc))
    assert omega == pytest.approx(omega_h, rel=0.02)


def test_cosimulated_mass_conserves_energy_to_the_step_accuracy():
    """Valve closed, K1 = c = 0: kinetic + oil energy stays constant up to the coupling/integration
    error, which shrinks with the step (first order: the coupling is explicit)."""
    M, L0, v0 = 50.0, 1.3, 0.2
    drifts = []
    for h in (2e-5, 1e-5):
        slave = make(K1=0.0, c=0.0, L=L0)
        p10, p20 = get(slave, "p1", "p2")
        V10, V20 = P.volumes(L0)
        r = _cosim_with_mass(slave, M, L0, v0, h, int(0.05 / h))

        def fluid(V, V0, p0):
            return -p0 * (V - V0) + P.beta * (V * np.log(V / V0) - V + V0)

        V1 = P.A1 * (P.b1 + P.b2 - r[:, 0]) + P.V01
        V2 = P.A2 * (r[:, 0] - P.b2) + P.V02
        E = 0.5 * M * r[:, 1] ** 2 + fluid(V1, V10, p10) + fluid(V2, V20, p20)
        drifts.append(np.max(np.abs(E - 0.5 * M * v0**2)) / (0.5 * M * v0**2))
    assert drifts[1] < 0.01
    assert drifts[0] / drifts[1] > 1.7


def test_saved_state_restores_bit_identically():
    slave = make(valve_type=1)
    set_inputs(slave, i=0.3 * P.i_rated, Ldot=0.02)
    for k in range(5):
        slave.do_step(k * 1e-3, 1e-3)
    saved = slave._fmu_state_to_bytes(slave._get_fmu_state())
    first = []
    for k in range(5, 15):
        slave.do_step(k * 1e-3, 1e-3)
        first.append(get(slave, *OUTPUTS))
    slave._set_fmu_state(slave._fmu_state_from_bytes(saved))
    second = []
    for k in range(5, 15):
        slave.do_step(k * 1e-3, 1e-3)
        second.append(get(slave, *OUTPUTS))
    assert first == second
