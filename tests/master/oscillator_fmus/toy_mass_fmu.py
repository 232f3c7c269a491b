"""Toy FMU for the adaptive-master tests: a point mass under a force held over the step.

x' = v, v' = F / m, integrated exactly for a constant F over the step; no feed-through.
"""

from __future__ import annotations

from fmus.common.slave import TableSlave
from fmus.common.variables import Variable


class ToyMass(TableSlave):
    """A mass m with position x and velocity v, driven by the force input F."""

    VARIABLES = (
        Variable("m", "parameter", 1.0, "kg", "mass"),
        Variable("x0", "parameter", 0.0, "m", "initial position"),
        Variable("F", "input", 0.0, "N", "force"),
        Variable("x", "output", 0.0, "m", "position", depends_on=()),
        Variable("v", "output", 0.0, "m/s", "velocity", depends_on=()),
    )
    #: the model's own state, saved with the FMU state (`fmus.common.slave`)
    STATE = ("pos", "vel")

    def setup(self) -> None:
        self.pos = float(self.values["x0"])
        self.vel = 0.0
        self.values["x"], self.values["v"] = self.pos, self.vel

    def step(self, t: float, h: float) -> None:
        a = self.values["F"] / self.values["m"]
        self.pos += self.vel * h + 0.5 * a * h * h
        self.vel += a * h
        self.values["x"], self.values["v"] = self.pos, self.vel
