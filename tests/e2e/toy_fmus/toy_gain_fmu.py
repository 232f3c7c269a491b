"""Toy FMU for the harness tests: a static gain y = k * u (direct feed-through)."""

from __future__ import annotations

from fmus.common.slave import TableSlave
from fmus.common.variables import Variable


class ToyGain(TableSlave):
    """y = k * u."""

    VARIABLES = (
        Variable("k", "parameter", 1.0, "1", "gain"),
        Variable("u", "input", 0.0, "m", "input"),
        Variable("y", "output", 0.0, "m", "k * u", depends_on=("u",)),
    )

    def setup(self) -> None:
        self.values["y"] = self.values["k"] * self.values["u"]

    def step(self, t: float, h: float) -> None:
        self.values["y"] = self.values["k"] * self.values["u"]
