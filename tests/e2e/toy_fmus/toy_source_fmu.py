"""Toy FMU for the harness tests: a step source y = y0 + amplitude * (t >= t_step).

Fault injection: from `t_fail` on, the model refuses the step with a ModelError (host sees
fmi2Discard); from `t_bug` on, the model raises a plain Python exception (a bug: fmi2Error with its
location); from `t_crash` on, do_step itself raises past TableSlave, as a foreign slave class
might (also fmi2Error: our export library has no path from Python to fmi2Fatal).
"""

from __future__ import annotations

from fmus.common.errors import ModelError
from fmus.common.slave import TableSlave
from fmus.common.variables import Variable

INF = 1e300


class ToySource(TableSlave):
    """Step source (no inputs)."""

    VARIABLES = (
        Variable("y0", "parameter", 0.0, "m", "value before the step"),
        Variable("amplitude", "parameter", 1.0, "m", "step height"),
        Variable("t_step", "parameter", 0.0, "s", "step time"),
        Variable("t_fail", "parameter", INF, "s", "time from which do_step reports a model error"),
        Variable("t_bug", "parameter", INF, "s", "time from which the model raises a RuntimeError"),
        Variable("t_crash", "parameter", INF, "s", "time from which do_step itself raises (fmi2Error)"),
        Variable("y", "output", 0.0, "m", "source output"),
    )

    def setup(self) -> None:
        self._output(0.0)

    def _output(self, t: float) -> None:
        v = self.values
        v["y"] = v["y0"] + (v["amplitude"] if t >= v["t_step"] - 1e-12 else 0.0)

    def step(self, t: float, h: float) -> None:
        t1 = t + h
        if t1 > self.values["t_fail"] + 1e-12:
            raise ModelError(f"toy failure requested at t_fail={self.values['t_fail']}")
        if t1 > self.values["t_bug"] + 1e-12:
            raise RuntimeError("toy bug requested")
        self._output(t1)

    def do_step(self, current_time: float, step_size: float) -> bool:
        if current_time + step_size > self.values["t_crash"] + 1e-12:
            raise RuntimeError("toy crash requested")  # past TableSlave: fmi2Error
        return super().do_step(current_time, step_size)
