"""Toy FMU for the adaptive-master tests: a linear spring and damper, F = -k x - c v (feed-through)."""

from __future__ import annotations

from fmus.common.slave import TableSlave
from fmus.common.variables import Variable


class ToySpring(TableSlave):
    """F = -k x - c v."""

    VARIABLES = (
        Variable("k", "parameter", 1.0, "N/m", "stiffness"),
        Variable("c", "parameter", 0.0, "N.s/m", "damping", variability="tunable"),  # set mid-run by a test
        Variable("x", "input", 0.0, "m", "position"),
        Variable("v", "input", 0.0, "m/s", "velocity"),
        Variable("F", "output", 0.0, "N", "spring and damper force", depends_on=("x", "v")),
    )

    def _law(self) -> None:
        self.values["F"] = -self.values["k"] * self.values["x"] - self.values["c"] * self.values["v"]

    def setup(self) -> None:
        self._law()

    def step(self, t: float, h: float) -> None:
        self._law()
