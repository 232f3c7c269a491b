"""Toy FMU for the harness tests: a first-order lag, exactly discretised, no feed-through.

dx/dt = (u + c * w - x) / tau, y = x.
"""

from __future__ import annotations

import math

from fmus.common.errors import ModelError
from fmus.common.slave import TableSlave
from fmus.common.variables import Variable


class ToyLag(TableSlave):
    """First-order lag with a position input u and a force input w through a compliance c."""

    VARIABLES = (
        Variable("tau", "parameter", 0.1, "s", "time constant"),
        Variable("c", "parameter", 0.0, "m/N", "compliance of the force input"),
        Variable("x0", "parameter", 0.0, "m", "initial state"),
        Variable("u", "input", 0.0, "m", "position input"),
        Variable("w", "input", 0.0, "N", "force input"),
        Variable("y", "output", 0.0, "m", "state", depends_on=()),
    )

    def setup(self) -> None:
        if not self.values["tau"] > 0:
            raise ModelError(f"parameter tau must be positive, got {self.values['tau']}")
        self.x = float(self.values["x0"])
        self.values["y"] = self.x

    def step(self, t: float, h: float) -> None:
        target = self.values["u"] + self.values["c"] * self.values["w"]
        self.x = target + (self.x - target) * math.exp(-h / self.values["tau"])
        self.values["y"] = self.x
