"""WrenchSetpoint FMU: a ramped, held and released wrench command (the ForceController's f_d_*, m_d_*)."""

from __future__ import annotations

from typing import Any

import numpy as np

from fmus.common.slave import TableSlave, real_slots
from fmus.common.vocabulary import COMMANDED_WRENCH
from fmus.controllers.wrench_setpoint.table import (
    WRENCH_SETPOINT_VARIABLES,
    command_profile,
    commanded_wrench,
)

_COMMAND = real_slots(WRENCH_SETPOINT_VARIABLES, COMMANDED_WRENCH)


class WrenchSetpoint(TableSlave):
    """hold x trapezoid(t) on each of the six wrench components; outputs after doStep(t, h) are those
    of t + h (as the Setpoint's)."""

    VARIABLES = WRENCH_SETPOINT_VARIABLES
    STATE = ("start_time",)
    description = "Desired wrench on the top member for the ForceController's force mode"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.start_time = 0.0
        self.hold = np.zeros(6)
        self.timing = (0.0, 0.0, 0.0)

    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self.start_time = float(start_time)
        self.request_setup()

    def setup(self) -> None:
        self.hold, self.timing = command_profile(self.values)
        self._write(self.start_time)

    def step(self, t: float, h: float) -> None:
        self._write(t + h)

    def _write(self, t: float) -> None:
        self.reals[_COMMAND] = commanded_wrench(self.hold, self.timing, t)
