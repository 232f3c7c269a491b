"""Toy FMU for the sweep tests: a step setpoint y = y_initial before t_step, y_final from t_step on."""

from __future__ import annotations

from fmus.common.slave import TableSlave
from fmus.common.variables import Variable


class SweepToySetpoint(TableSlave):
    """Step setpoint on the `y` axis (no inputs)."""

    VARIABLES = (
        Variable("y_initial", "parameter", 0.0, "m", "value before the step"),
        Variable("y_final", "parameter", 1.0, "m", "value from t_step on"),
        Variable("t_step", "parameter", 0.1, "s", "step time"),
        Variable("y", "output", 0.0, "m", "setpoint"),
    )

    def setup(self) -> None:
        self._output(0.0)

    def _output(self, t: float) -> None:
        v = self.values
        v["y"] = v["y_final"] if t >= v["t_step"] - 1e-12 else v["y_initial"]

    def step(self, t: float, h: float) -> None:
        self._output(t + h)
