"""FMU adapter of the hydraulic actuator of one limb (no physics here: see actuator.py)."""

from __future__ import annotations

from typing import Any

from fmus.common.slave import TableSlave, real_slots
from fmus.common.vocabulary import (
    ACTUATOR_OUTPUTS,
    LIMB_FORCE,
    LIMB_LENGTH,
    LIMB_RATE,
    MEASURED_FORCE,
    SPOOL_POSITION_COMMAND,
    VALVE_CURRENT,
)
from fmus.hydraulics.actuator import (
    ActuatorParams,
    ActuatorState,
    ActuatorStepper,
    force_value,
    measured_force_value,
    output_values,
)
from fmus.hydraulics.table import VARIABLES, actuator_parameters, initial_actuator_state

#: the order of ActuatorStepper.advance_values
_INPUTS = real_slots(VARIABLES, (VALVE_CURRENT, SPOOL_POSITION_COMMAND, LIMB_LENGTH, LIMB_RATE))
_LIMB = real_slots(VARIABLES, (LIMB_LENGTH, LIMB_RATE))
#: the outputs in the table's order (one slice): F, F_meas (output_values), the state p1, p2, xs, then Q2, Q1
_OUTPUTS = real_slots(VARIABLES, ACTUATOR_OUTPUTS)
_FORCES = real_slots(VARIABLES, (LIMB_FORCE, MEASURED_FORCE))


class HydraulicActuator(TableSlave):
    """Cylinder + servovalve or proportional valve of one limb (instantiated once per limb).

    The state is kept as the plain tuple `state_values` (p1, p2, xs, vs) and advanced with
    `ActuatorStepper.advance_values`, so a step builds no records; `state` is its `ActuatorState`."""

    VARIABLES = VARIABLES
    STATE = ("state_values",)
    description = "Hydraulic actuator of one Stewart platform limb: cylinder and valve (Nanua, App. B)"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.params: ActuatorParams | None = None
        self.state_values: tuple[float, float, float, float] | None = None
        self.stepper: ActuatorStepper | None = None

    @property
    def state(self) -> ActuatorState | None:
        """The actuator state (None before the set-up)."""
        return None if self.state_values is None else ActuatorState(*self.state_values)

    @state.setter
    def state(self, state: ActuatorState) -> None:
        self.state_values = (state.p1, state.p2, state.xs, state.vs)

    def setup(self) -> None:
        v = self.values
        self.params = actuator_parameters(v)
        self.state = initial_actuator_state(v, v["L"], v["F_init"])
        self.stepper = ActuatorStepper(self.params)
        self._write_outputs()

    def step(self, t: float, h: float) -> None:
        r = self.reals
        i, xs_cmd, L, Ldot = r[_INPUTS].tolist()
        state = self.state_values = self.stepper.advance_values(*self.state_values, i, xs_cmd, L, Ldot, h)
        p1, p2, xs, _ = state
        F, F_meas, Q1, Q2 = output_values(p1, p2, xs, L, Ldot, self.params)
        r[_OUTPUTS] = (F, F_meas, p1, p2, xs, Q2, Q1)

    def _write_outputs(self) -> None:
        p1, p2, xs, _ = self.state_values
        L, Ldot = self.reals[_LIMB].tolist()
        F, F_meas, Q1, Q2 = output_values(p1, p2, xs, L, Ldot, self.params)
        self.reals[_OUTPUTS] = (F, F_meas, p1, p2, xs, Q2, Q1)

    def feedthrough(self) -> None:
        """F and F_meas depend directly on L and Ldot (damping, end stops): refresh them for new inputs."""
        if self.state_values is not None:
            p1, p2 = self.state_values[0], self.state_values[1]
            L, Ldot = self.reals[_LIMB].tolist()
            self.reals[_FORCES] = (force_value(p1, p2, L, Ldot, self.params),
                                   measured_force_value(p1, p2, L, Ldot, self.params))
