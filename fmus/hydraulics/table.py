"""Declared variable table of the HydraulicActuator FMU (pure: no FMI imports).

The single source of the FMU's variables, units, start values, feed-through (`depends_on`) and
of the variable table in fmus/hydraulics/README.md (see `buildtools.readme_tables`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields

from fmus.common.variables import Variable
from fmus.common.vocabulary import (
    HOLDING_FORCE,
    INITIAL_FORCE,
    LIMB_FORCE,
    LIMB_LENGTH,
    LIMB_RATE,
    MEASURED_FORCE,
    SPOOL_POSITION,
    SPOOL_POSITION_COMMAND,
    VALVE_CURRENT,
)
from fmus.hydraulics.actuator import (
    INIT_EQUILIBRIUM,
    INIT_EQUILIBRIUM_INPUT,
    ActuatorParams,
    ActuatorState,
    initial_state,
)

_P = ActuatorParams()

#: (name, unit, description) of every `ActuatorParams` field exposed as an FMU parameter
_PARAMETERS: tuple[tuple[str, str, str], ...] = (
    ("valve_type", "", "valve model: 1 = two-stage servovalve (input i), 2 = proportional (input xs_cmd)"),
    ("force_sensor", "", "F_meas from: 1 = a load cell in the rod (F, friction and stops included), "
                         "2 = chamber pressure transducers (p2 A2 - p1 A1)"),
    ("A1", "m2", "rod-side (annulus) piston area, chamber 1"),
    ("A2", "m2", "cap-side piston area, chamber 2"),
    ("b1", "m", "stroke: the limb length spans b2 .. b1 + b2"),
    ("b2", "m", "limb length with the cap chamber empty (fully retracted)"),
    ("V01", "m3", "dead volume of chamber 1 (rod side: ports, hoses)"),
    ("V02", "m3", "dead volume of chamber 2 (cap side: ports, hoses)"),
    ("beta", "Pa", "effective bulk modulus of the oil (with hoses and entrained air)"),
    ("ps", "Pa", "supply pressure (absolute)"),
    ("pr", "Pa", "return pressure (absolute)"),
    ("K1", "m3/(s.Pa)", "laminar cross-piston leakage coefficient, flow K1 (p1 - p2) from 1 to 2"),
    ("c", "N.s/m", "viscous damping of the prismatic joint, force -c Ldot"),
    ("Ks", "m2/(s.Pa0.5)", "orifice flow gain: Q = Ks x sqrt(dp) per metering land"),
    ("x_max", "m", "maximum spool opening (both valves): port width and spool at rated command"),
    ("dp_reg", "Pa", "width of the regularised orifice square root near zero pressure drop"),
    ("i_rated", "A", "servovalve rated current: steady spool x_max; the current saturates here"),
    ("omega_v", "rad/s", "servovalve natural frequency of the second-order spool model"),
    ("zeta_v", "1", "servovalve damping ratio of the second-order spool model"),
    ("tau_v", "s", "proportional valve time constant of the first-order spool model"),
    ("k_stop", "N/m", "stroke end-stop stiffness"),
    ("c_stop", "N.s/m", "stroke end-stop damping (active only in contact, the stop never pulls)"),
    ("p_cav", "Pa", "cavitation pressure (absolute): floor of both chamber pressures"),
    ("dp_cav", "Pa", "band above p_cav in which air release softens a draining chamber"),
    ("p_relief", "Pa", "port relief valve setting: above it a chamber dumps oil to return"),
    ("K_relief", "m3/(s.Pa)", "port relief valve conductance above p_relief"),
    ("h_sub", "s", "largest internal sub-step of the pressure integrator (ROS2)"),
)

PARAMETER_NAMES: tuple[str, ...] = tuple(name for name, _, _ in _PARAMETERS)

#: at initialisation the force feeds through Ldot (damping) and F_init (init_mode 2 pressures), not L:
#: the initial length must lie inside the stroke, where no end stop acts
_AT_INITIALISATION = (LIMB_RATE, INITIAL_FORCE)

VARIABLES: tuple[Variable, ...] = (
    *(Variable(name, "parameter", getattr(_P, name), unit, desc) for name, unit, desc in _PARAMETERS),
    Variable("init_mode", "parameter", INIT_EQUILIBRIUM, "",
             "initial pressures: 0 = p1_0 and p2_0; 1 = equilibrium holding F_hold at the initial L; "
             "2 = equilibrium holding the input F_init"),
    Variable("p1_0", "parameter", 10.65e6, "Pa", "initial pressure of chamber 1 (init_mode 0)"),
    Variable("p2_0", "parameter", 10.65e6, "Pa", "initial pressure of chamber 2 (init_mode 0)"),
    Variable(HOLDING_FORCE, "parameter", 0.0, "N", "force held at rest at the start (init_mode 1)"),
    Variable(VALVE_CURRENT, "input", 0.0, "A", "servovalve current (valve_type 1); positive extends"),
    Variable(SPOOL_POSITION_COMMAND, "input", 0.0, "m",
             "proportional spool command (valve_type 2), positive extends"),
    Variable(LIMB_LENGTH, "input", _P.b2 + 0.5 * _P.b1, "m",
             "limb length, base joint to top joint; its value at initialisation is the initial length"),
    Variable(LIMB_RATE, "input", 0.0, "m/s", "limb length rate"),
    Variable(INITIAL_FORCE, "input", 0.0, "N",
             "force to hold at rest, read at initialisation only (init_mode 2): the platform's F_hold"),
    Variable(LIMB_FORCE, "output", 0.0, "N",
             "actuator force along the limb, positive extends: p2 A2 - p1 A1 - c Ldot + end stops",
             depends_on=(LIMB_LENGTH, LIMB_RATE), initial_depends_on=_AT_INITIALISATION),
    Variable(MEASURED_FORCE, "output", 0.0, "N",
             "measured force: F (load cell, force_sensor 1) or p2 A2 - p1 A1 (pressure transducers, 2)",
             depends_on=(LIMB_LENGTH, LIMB_RATE), initial_depends_on=_AT_INITIALISATION),
    Variable("p1", "output", 0.0, "Pa", "pressure of chamber 1 (rod side, absolute)",
             initial_depends_on=(INITIAL_FORCE,)),
    Variable("p2", "output", 0.0, "Pa", "pressure of chamber 2 (cap side, absolute)",
             initial_depends_on=(INITIAL_FORCE,)),
    Variable(SPOOL_POSITION, "output", 0.0, "m", "spool position (positive connects supply to chamber 2)"),
    Variable("Q2", "output", 0.0, "m3/s", "net flow from the valve into chamber 2"),
    Variable("Q1", "output", 0.0, "m3/s", "net flow out of chamber 1 into the valve"),
)

assert set(PARAMETER_NAMES) == {f.name for f in fields(ActuatorParams) if f.init}, "table out of sync"


def actuator_parameters(values: Mapping[str, object]) -> ActuatorParams:
    """The model constants from FMU parameter values (validated by ActuatorParams)."""
    return ActuatorParams(**{name: values[name] for name in PARAMETER_NAMES})


def initial_actuator_state(values: Mapping[str, object], L: float, F_init: float) -> ActuatorState:
    """The start of one actuator from its FMU values at limb length L (m): init_mode 0 the given
    pressures, 1 equilibrium holding the parameter F_hold, 2 equilibrium holding F_init (N), the value
    of the input F_init at initialisation (the platform's holding force in the scenarios)."""
    mode = int(values["init_mode"])
    F_hold = float(F_init) if mode == INIT_EQUILIBRIUM_INPUT else float(values["F_hold"])
    return initial_state(actuator_parameters(values), float(L), mode, float(values["p1_0"]),
                         float(values["p2_0"]), F_hold)
