"""Hydraulic actuator of one limb: cylinder (Appendix B) + valve, pure model (no FMI).

Public interface (a contract with the monolithic ODE and the FMU adapter):

* `ActuatorParams`: every constant, SI, validated (`ModelError` names the parameter).
* `ActuatorState(p1, p2, xs, vs)`, `ActuatorInputs(i, xs_cmd, L, Ldot)`.
* `derivatives(state, inputs, params) -> ActuatorRates`: the right-hand side d/dt of the state.
* `force(state, L, Ldot, params)`: actuator force along the limb (b10) plus the end stops.
* `measured_force(state, params)`: what the chamber pressure transducers report.
* `initial_state(params, L, ...)`: given pressures or equilibrium holding a force.
* `ActuatorStepper(params).advance(state, inputs, h)`: the FMU's internal integrator (the sub-step
  loop of `fmus.hydraulics.kernel`, compiled with numba where it is present, plain Python otherwise).

Integrator: the spool is advanced with its exact zero-order-hold transition; the two stiff pressure
states with the 2-stage L-stable Rosenbrock method ROS2 (Verwer, Spee, Blom, Hundsdorfer 1999,
gamma = 1 + 1/sqrt(2); second order for any Jacobian approximation, so the time dependence of the
opening and volumes needs no extra term) using the analytic 2x2 Jacobian, on `ceil(h / h_sub)`
equal sub-steps. Within a step the limb length is extrapolated with the held rate,
L(t) = L + Ldot (t - t_n), so the volumes stay consistent with the flow term A Ldot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from fmus.common.errors import ModelError
from fmus.common.jit import python_function
from fmus.common.parameters import REFERENCE
from fmus.common.substeps import substeps
from fmus.hydraulics.cylinder import (
    PressureConstants,
    chamber_volumes,
    end_stop_force,
    hydraulic_force,
    pressure_rates,
    valve_flows,
)
from fmus.hydraulics.kernel import AVAILABLE as KERNEL_AVAILABLE
from fmus.hydraulics.kernel import STATUS_OK, advance_kernel, pack_constants
from fmus.hydraulics.valves import PROPORTIONAL, SERVO, VALVE_TYPES, SpoolTransition, opening, spool_rates
from fmus.hydraulics.valves import spool_target as _spool_target

_CYL = REFERENCE.cylinder
_VALVE = REFERENCE.valve
_SERVO = REFERENCE.servo_valve
_PROP = REFERENCE.proportional_valve

#: ROS2 constant gamma = 1 + 1/sqrt(2)
_GAMMA = 1.0 + 1.0 / math.sqrt(2.0)

LOAD_CELL = 1
PRESSURE_TRANSDUCERS = 2
FORCE_SENSORS = frozenset({LOAD_CELL, PRESSURE_TRANSDUCERS})

INIT_GIVEN_PRESSURES = 0
INIT_EQUILIBRIUM = 1
#: equilibrium holding the force given at initialisation by the FMU input F_init (e.g. connected to
#: the platform's holding forces), so the load need not be known when the scenario is written
INIT_EQUILIBRIUM_INPUT = 2


@dataclass(frozen=True)
class ActuatorParams:
    """Constants of one actuator (SI). Field names are the FMU parameter names."""

    A1: float = _CYL.area_rod_side  # m^2: rod-side (annulus) area
    A2: float = _CYL.area_cap  # m^2: cap-side area
    b1: float = _CYL.b1  # m: stroke
    b2: float = _CYL.b2  # m: limb length with the cap chamber empty
    V01: float = _CYL.dead_volume_rod  # m^3: dead volume of chamber 1 (rod side)
    V02: float = _CYL.dead_volume_cap  # m^3: dead volume of chamber 2 (cap side)
    beta: float = _CYL.bulk_modulus  # Pa: effective bulk modulus
    ps: float = _CYL.supply_pressure  # Pa (absolute): supply pressure
    pr: float = _CYL.return_pressure  # Pa (absolute): return pressure
    K1: float = _CYL.leakage  # m^3/(s Pa): laminar cross-piston leakage coefficient
    c: float = _CYL.damping  # N s/m: viscous damping of the prismatic joint
    Ks: float = _VALVE.flow_gain  # m^2/(s Pa^0.5): orifice flow gain per unit opening
    x_max: float = _VALVE.max_opening  # m: maximum spool opening (both valves)
    dp_reg: float = _VALVE.pressure_regularisation  # Pa: width of the regularised square root
    valve_type: int = SERVO  # 1 = two-stage servovalve (input i), 2 = proportional (input xs_cmd)
    force_sensor: int = 1  # 1 = load cell in the rod (LOAD_CELL), 2 = chamber pressure transducers
    i_rated: float = _SERVO.rated_current  # A: servovalve rated current (-> x_max)
    omega_v: float = float(_SERVO.natural_frequency)  # rad/s: servovalve natural frequency
    zeta_v: float = _SERVO.damping_ratio  # 1: servovalve damping ratio
    tau_v: float = _PROP.time_constant  # s: proportional valve time constant
    k_stop: float = 2.0e7  # N/m: end-stop stiffness (~2x the mid-stroke oil stiffness)
    c_stop: float = 3.0e4  # N s/m: end-stop damping (damping ratio ~0.5 on a 50 kg share)
    p_cav: float = 0.0  # Pa (absolute): cavitation pressure, the floor of both chambers
    dp_cav: float = 1.0e5  # Pa: band above p_cav over which air release softens the oil
    p_relief: float = 25.0e6  # Pa: port relief (anti-shock) valve setting, ~1.2 ps
    K_relief: float = 1.0e-9  # m^3/(s Pa): relief conductance: 1 l/s (~max valve flow) at 1 MPa override
    h_sub: float = 1.0e-4  # s: largest internal sub-step of the pressure integrator
    k: PressureConstants = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "k":
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise ModelError(f"parameter {f.name} must be a finite number (got {value!r})")
        positive = ("A1", "A2", "b1", "b2", "V01", "V02", "beta", "Ks", "x_max", "dp_reg", "i_rated",
                    "omega_v", "zeta_v", "tau_v", "dp_cav", "h_sub")
        for name in ("K1", "c", "k_stop", "c_stop", "p_cav", "K_relief"):
            if getattr(self, name) < 0.0:
                raise ModelError(f"parameter {name} must be >= 0 (got {getattr(self, name)!r})")
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ModelError(f"parameter {name} must be > 0 (got {getattr(self, name)!r})")
        if self.force_sensor not in FORCE_SENSORS:
            raise ModelError(
                f"parameter force_sensor must be one of {sorted(FORCE_SENSORS)} (got {self.force_sensor!r})"
            )
        if self.valve_type not in VALVE_TYPES:
            raise ModelError(
                f"parameter valve_type must be one of {sorted(VALVE_TYPES)} (got {self.valve_type!r})"
            )
        if not self.pr > self.p_cav:
            raise ModelError(f"parameter pr ({self.pr!r} Pa) must be above p_cav ({self.p_cav!r} Pa)")
        if not self.ps > self.pr:
            raise ModelError(f"parameter ps ({self.ps!r} Pa) must be above pr ({self.pr!r} Pa)")
        if not self.p_relief > self.pr:
            raise ModelError(f"parameter p_relief ({self.p_relief!r} Pa) must be above pr ({self.pr!r} Pa)")
        k = PressureConstants(
            A1=float(self.A1), A2=float(self.A2), b1=float(self.b1), b2=float(self.b2),
            V01=float(self.V01), V02=float(self.V02), beta=float(self.beta), ps=float(self.ps),
            pr=float(self.pr), K1=float(self.K1), Ks=float(self.Ks), dp_reg2=float(self.dp_reg) ** 2,
            p_cav=float(self.p_cav), dp_cav=float(self.dp_cav), p_relief=float(self.p_relief),
            K_relief=float(self.K_relief),
        )
        object.__setattr__(self, "k", k)

    @property
    def L_min(self) -> float:
        """Shortest limb length of the stroke (m): b2."""
        return self.b2

    @property
    def L_max(self) -> float:
        """Longest limb length of the stroke (m): b1 + b2."""
        return self.b1 + self.b2

    def volumes(self, L: float) -> tuple[float, float]:
        """(V1, V2) chamber volumes (m^3) at limb length L."""
        return chamber_volumes(L, self.k)

    def hydraulic_stiffness(self, L: float) -> float:
        """Oil-column stiffness beta (A2^2/V2 + A1^2/V1) (N/m) at limb length L, valve closed."""
        V1, V2 = self.volumes(L)
        return self.beta * (self.A2**2 / V2 + self.A1**2 / V1)


@dataclass(frozen=True)
class ActuatorState:
    """State of one actuator: chamber pressures (Pa), spool position (m) and velocity (m/s).

    `vs` is a state of the servovalve only; it stays 0 for the first-order proportional valve.
    """

    p1: float
    p2: float
    xs: float = 0.0
    vs: float = 0.0


@dataclass(frozen=True)
class ActuatorRates:
    """Time derivative of an `ActuatorState`: Pa/s, Pa/s, m/s, m/s^2."""

    dp1: float
    dp2: float
    dxs: float
    dvs: float


@dataclass(frozen=True)
class ActuatorInputs:
    """Inputs: servovalve current `i` (A), proportional spool command `xs_cmd` (m), limb length
    `L` (m) and rate `Ldot` (m/s). Only the command of the active valve type is used."""

    i: float = 0.0
    xs_cmd: float = 0.0
    L: float = 1.4
    Ldot: float = 0.0


def check_inputs(inputs: ActuatorInputs) -> None:
    """Raise ModelError naming the first non-finite input."""
    check_input_values(inputs.i, inputs.xs_cmd, inputs.L, inputs.Ldot)


def check_input_values(i: float, xs_cmd: float, L: float, Ldot: float) -> None:
    """`check_inputs` on plain numbers: one sum says whether all are finite (a NaN or an infinity
    makes it non-finite; finite values can only overflow it), the loop runs only to name the culprit."""
    if math.isfinite(i + xs_cmd + L + Ldot):
        return
    for name, value in (("i", i), ("xs_cmd", xs_cmd), ("L", L), ("Ldot", Ldot)):
        if not math.isfinite(value):
            raise ModelError(f"input {name} is not finite ({value})")


def spool_target(inputs: ActuatorInputs, params: ActuatorParams) -> float:
    """Steady spool position (m) commanded by the active input, after saturation."""
    return _spool_target(params.valve_type, inputs.i, inputs.xs_cmd, params.x_max, params.i_rated)


def derivatives(state: ActuatorState, inputs: ActuatorInputs, params: ActuatorParams) -> ActuatorRates:
    """d/dt of the state at the given inputs (pure; for a monolithic ODE solver).

    The pressure rates are `fmus.hydraulics.cylinder.pressure_rates` at the hydraulic opening
    clip(xs, +-x_max); the spool follows `fmus.hydraulics.valves.spool_rates`.
    """
    dp1, dp2 = pressure_rates(state.p1, state.p2, opening(state.xs, params.x_max), inputs.L, inputs.Ldot,
                              params.k)
    dxs, dvs = spool_rates(params.valve_type, state.xs, state.vs, spool_target(inputs, params),
                           params.omega_v, params.zeta_v, params.tau_v)
    return ActuatorRates(dp1, dp2, dxs, dvs)


def force(state: ActuatorState, L: float, Ldot: float, params: ActuatorParams) -> float:
    """Actuator force along the limb (N), positive extends: (b10) plus the end stops,
    F = p2 A2 - p1 A1 - c Ldot + F_stop(L, Ldot)."""
    return force_value(state.p1, state.p2, L, Ldot, params)


def force_value(p1: float, p2: float, L: float, Ldot: float, params: ActuatorParams) -> float:
    """`force` on plain numbers (the chamber pressures p1, p2 in Pa)."""
    return (
        hydraulic_force(p1, p2, params.A1, params.A2)
        - params.c * Ldot
        + end_stop_force(L, Ldot, params.b1, params.b2, params.k_stop, params.c_stop)
    )


def measured_force(state: ActuatorState, L: float, Ldot: float, params: ActuatorParams) -> float:
    """What the force sensor reports (N), ideal.

    A load cell in the rod (force_sensor 1, the default) carries the whole actuator force F, joint
    friction and end stops included, so it depends directly on L and Ldot; the linearised analysis
    of the force scheme assumes this sensor. Chamber pressure transducers (force_sensor 2) give
    p2 A2 - p1 A1, which excludes the friction and the stops (they act outside the chambers).
    """
    return measured_force_value(state.p1, state.p2, L, Ldot, params)


def measured_force_value(p1: float, p2: float, L: float, Ldot: float, params: ActuatorParams) -> float:
    """`measured_force` on plain numbers (the chamber pressures p1, p2 in Pa)."""
    if params.force_sensor == LOAD_CELL:
        return force_value(p1, p2, L, Ldot, params)
    return hydraulic_force(p1, p2, params.A1, params.A2)


def flows(state: ActuatorState, params: ActuatorParams) -> tuple[float, float]:
    """(Q1, Q2) (m^3/s): Q1 net flow out of chamber 1 into the valve, Q2 net valve flow into chamber 2."""
    return valve_flows(state.p1, state.p2, opening(state.xs, params.x_max), params.k)


def output_values(
    p1: float, p2: float, xs: float, L: float, Ldot: float, params: ActuatorParams
) -> tuple[float, float, float, float]:
    """(F, F_meas, Q1, Q2) of the state (p1, p2, xs) at limb length L and rate Ldot: `force`,
    `measured_force` and `flows` in one call on plain numbers (the FMU's outputs after a step)."""
    F = force_value(p1, p2, L, Ldot, params)
    F_meas = F if params.force_sensor == LOAD_CELL else hydraulic_force(p1, p2, params.A1, params.A2)
    Q1, Q2 = valve_flows(p1, p2, opening(xs, params.x_max), params.k)
    return F, F_meas, Q1, Q2


def equilibrium_pressures(F_hold: float, params: ActuatorParams) -> tuple[float, float]:
    """(p1, p2) holding `F_hold` (N) at rest with the valve centred.

    Force balance p2 A2 - p1 A1 = F_hold plus the equal-drop rule ps - p2 = p1 - pr (both metering
    lands of a matched valve see the same pressure drop, so both chambers sit near mid pressure:
    F_hold = 0 gives p2 = 8.6 MPa, p1 = 12.7 MPa with the reference set):
        p2 = (F_hold + (ps + pr) A1) / (A1 + A2),  p1 = ps + pr - p2.
    """
    ps, pr, A1, A2 = params.ps, params.pr, params.A1, params.A2
    F_max = ps * A2 - pr * A1
    F_min = pr * A2 - ps * A1
    if not (math.isfinite(F_hold) and F_min <= F_hold <= F_max):
        raise ModelError(
            f"parameter F_hold = {F_hold!r} N cannot be held with pressures between pr and ps: "
            f"range [{F_min:.6g}, {F_max:.6g}] N"
        )
    p2 = (F_hold + (ps + pr) * A1) / (A1 + A2)
    return ps + pr - p2, p2


def initial_state(
    params: ActuatorParams,
    L: float,
    init_mode: int = INIT_EQUILIBRIUM,
    p1_0: float = 0.0,
    p2_0: float = 0.0,
    F_hold: float = 0.0,
) -> ActuatorState:
    """Initial state at limb length `L` (m), spool centred and at rest.

    init_mode 0: the given pressures p1_0, p2_0 (Pa); 1 and 2: equilibrium holding F_hold (N) (the
    FMU passes its parameter F_hold for 1 and its input F_init for 2), see
    `equilibrium_pressures`.
    """
    if not (math.isfinite(L) and params.L_min <= L <= params.L_max):
        raise ModelError(
            f"initial limb length L = {L!r} m is outside the stroke [b2, b1 + b2] = "
            f"[{params.L_min:.6g}, {params.L_max:.6g}] m"
        )
    if init_mode == INIT_GIVEN_PRESSURES:
        for name, p in (("p1_0", p1_0), ("p2_0", p2_0)):
            if not (math.isfinite(p) and p > params.p_cav):
                raise ModelError(f"parameter {name} must be a finite pressure above p_cav (got {p!r} Pa)")
        return ActuatorState(float(p1_0), float(p2_0), 0.0, 0.0)
    if init_mode in (INIT_EQUILIBRIUM, INIT_EQUILIBRIUM_INPUT):
        p1, p2 = equilibrium_pressures(F_hold, params)
        return ActuatorState(p1, p2, 0.0, 0.0)
    raise ModelError(
        f"parameter init_mode must be 0 (given pressures), 1 (equilibrium holding F_hold) or 2 "
        f"(equilibrium holding the input F_init) (got {init_mode!r})"
    )


class ActuatorStepper:
    """The FMU's internal integrator: advances an `ActuatorState` over a communication step."""

    def __init__(self, params: ActuatorParams, compiled: bool | None = None) -> None:
        """`compiled`: run the compiled sub-step loop (default: whenever numba is available); False
        runs the same source as plain Python (the path without numba)."""
        self.params = params
        self.spool = SpoolTransition(params.valve_type, params.omega_v, params.zeta_v, params.tau_v)
        self._n_sub: dict[float, int] = {}
        #: per step size h: (n, hs, spool transition over hs) for the compiled kernel
        self._plan: dict[float, tuple[int, float, tuple[float, float, float, float]]] = {}
        self.compiled = KERNEL_AVAILABLE if compiled is None else bool(compiled) and KERNEL_AVAILABLE
        self._loop = advance_kernel if self.compiled else python_function(advance_kernel)
        #: the constants as the sub-step loop reads them: packed for numba, the record in plain Python
        self._constants = pack_constants(params.k) if self.compiled else params.k
        self._servo = params.valve_type == SERVO
        self._valve = (params.valve_type, params.x_max, params.i_rated)  # the spool target's constants

    def substeps(self, h: float) -> int:
        """Number of equal sub-steps used for a step h: ceil(h / h_sub)."""
        n = self._n_sub.get(h)
        if n is None:
            n = substeps(h, self.params.h_sub)
            self._n_sub[h] = n
        return n

    def _step_plan(self, h: float) -> tuple[int, float, tuple[float, float, float, float]]:
        plan = self._plan.get(h)
        if plan is None:
            n = self.substeps(h)
            hs = h / n
            if len(self._plan) > 16:
                self._plan.clear()
            plan = (n, hs, self.spool._matrix(hs))
            self._plan[h] = plan
        return plan

    def advance(self, state: ActuatorState, inputs: ActuatorInputs, h: float) -> ActuatorState:
        """State after `h` seconds with the inputs held (L extrapolated with Ldot), by the sub-step
        loop `fmus.hydraulics.kernel.advance_kernel` (compiled when numba is available)."""
        return ActuatorState(*self.advance_values(
            state.p1, state.p2, state.xs, state.vs, inputs.i, inputs.xs_cmd, inputs.L, inputs.Ldot, h
        ))

    def advance_values(
        self, p1: float, p2: float, xs: float, vs: float, i: float, xs_cmd: float, L: float, Ldot: float,
        h: float,
    ) -> tuple[float, float, float, float]:
        """`advance` on plain numbers, without the state and input records (the FMU's hot path):
        (p1, p2, xs, vs) after h from the state (p1, p2, xs, vs) with the inputs (i, xs_cmd, L, Ldot)."""
        if not math.isfinite(i + xs_cmd + L + Ldot):  # see check_input_values
            check_input_values(i, xs_cmd, L, Ldot)
        plan = self._plan.get(h)
        if plan is None:  # a step size not seen yet (a refused one is never planned)
            if not (h > 0.0 and math.isfinite(h)):
                raise ModelError(f"step size h must be > 0 (got {h!r})")
            plan = self._step_plan(h)
        n, hs, (a, b, c, d) = plan
        valve_type, x_max, i_rated = self._valve
        target = _spool_target(valve_type, i, xs_cmd, x_max, i_rated)
        status, p1, p2, xs, vs = self._loop(
            float(p1), float(p2), float(xs), float(vs), float(target),
            float(L), float(Ldot), n, hs, _GAMMA, float(x_max), self._servo,
            a, b, c, d, self._constants,
        )
        if status != STATUS_OK:
            raise ModelError(f"pressure integration failed (p1={p1}, p2={p2}); check the parameters")
        return p1, p2, xs, vs


__all__ = [
    "INIT_EQUILIBRIUM",
    "INIT_EQUILIBRIUM_INPUT",
    "INIT_GIVEN_PRESSURES",
    "PROPORTIONAL",
    "SERVO",
    "ActuatorInputs",
    "ActuatorParams",
    "ActuatorRates",
    "ActuatorState",
    "ActuatorStepper",
    "check_input_values",
    "check_inputs",
    "derivatives",
    "equilibrium_pressures",
    "flows",
    "force",
    "force_value",
    "initial_state",
    "measured_force",
    "measured_force_value",
    "output_values",
    "spool_target",
]
