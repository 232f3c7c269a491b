"""Setpoint FMU: the desired pose and twist (fmus.controllers.setpoint.setpoint) as FMU outputs."""

from __future__ import annotations

from typing import Any

from fmus.common.slave import TableSlave, real_slots
from fmus.common.vocabulary import DESIRED
from fmus.controllers.setpoint.setpoint import SetpointParameters, setpoint
from fmus.controllers.setpoint.table import SETPOINT_VARIABLES, setpoint_parameters

_POSE, _TWIST = real_slots(SETPOINT_VARIABLES, DESIRED[:6]), real_slots(SETPOINT_VARIABLES, DESIRED[6:])


class Setpoint(TableSlave):
    """Step, smooth point-to-point or sine reference; outputs after doStep(t, h) are those of t + h."""

    VARIABLES = SETPOINT_VARIABLES
    STATE = ("start_time",)
    description = "Desired pose and twist of the Stewart platform's top member"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.start_time = 0.0
        self.params: SetpointParameters | None = None

    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self.start_time = float(start_time)
        self.request_setup()

    def setup(self) -> None:
        self.params = setpoint_parameters(self.values)
        self._write(self.start_time)

    def step(self, t: float, h: float) -> None:
        self._write(t + h)

    def _write(self, t: float) -> None:
        pose, twist = setpoint(self.params, t)
        r = self.reals
        r[_POSE] = pose
        r[_TWIST] = twist
