"""FMU adapter of the hydraulic actuator of one limb (no physics here: see actuator.py)."""

from __future__ import annotations

from typing import Any

from fmus.common.slave import TableSlave
from fmus.hydraulics.actuator import (
    ActuatorInputs,
    ActuatorParams,
    ActuatorState,
    ActuatorStepper,
    flows,
    force,
    measured_force,
)
from fmus.hydraulics.table import VARIABLES, actuator_parameters, initial_actuator_state


class HydraulicActuator(TableSlave):
    """Cylinder + servovalve or proportional valve of one limb (instantiated once per limb)."""

    VARIABLES = VARIABLES
    description = "Hydraulic actuator of one Stewart platform limb: cylinder and valve (Nanua, App. B)"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.params: ActuatorParams | None = None
        self.state: ActuatorState | None = None
        self.stepper: ActuatorStepper | None = None

    def setup(self) -> None:
        v = self.values
        self.params = actuator_parameters(v)
        self.state = initial_actuator_state(v, v["L"], v["F_init"])
        self.stepper = ActuatorStepper(self.params)
        self._write_outputs()

    def step(self, t: float, h: float) -> None:
        v = self.values
        inputs = ActuatorInputs(v["i"], v["xs_cmd"], v["L"], v["Ldot"])
        self.state = self.stepper.advance(self.state, inputs, h)
        self._write_outputs()

    def _write_outputs(self) -> None:
        v, s, p = self.values, self.state, self.params
        v["F"] = force(s, v["L"], v["Ldot"], p)
        v["F_meas"] = measured_force(s, v["L"], v["Ldot"], p)
        v["p1"] = s.p1
        v["p2"] = s.p2
        v["xs"] = s.xs
        v["Q1"], v["Q2"] = flows(s, p)

    def feedthrough(self) -> None:
        """F and F_meas depend directly on L and Ldot (damping, end stops): refresh them for new inputs."""
        if self.state is not None:
            v = self.values
            v["F"] = force(self.state, v["L"], v["Ldot"], self.params)
            v["F_meas"] = measured_force(self.state, v["L"], v["Ldot"], self.params)
