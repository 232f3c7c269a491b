"""A tiny FMU for the host tests (always built, so the host machinery is always exercised).

`ToyHost`: parameter `k`, input `u`, outputs `y = k * u` (direct feed-through) and `x`, the
explicit-Euler integral of `k * u` over the communication steps (`x += k * u * h`). It imports
numpy and logs where numpy, the standard library and libpython came from, so a host test can check which
Python environment the FMU ran in.
"""

from __future__ import annotations

import os
import sys

import numpy as np

from fmus.common.slave import TableSlave
from fmus.common.variables import Variable


def _libpython() -> str:
    """The libpython mapped into this process ("none" when Python is the executable itself)."""
    try:
        with open("/proc/self/maps") as maps:
            found = sorted({line.split()[-1] for line in maps if "/libpython" in line})
    except OSError:
        return "unknown"
    return ",".join(os.path.realpath(p) for p in found) or "none"


class ToyHost(TableSlave):
    """y = k u; x = integral of k u (explicit Euler over the communication steps)."""

    STATE = ("x",)
    VARIABLES = (
        Variable("k", "parameter", 2.0, "1", "gain"),
        Variable("x0", "parameter", 0.0, "m", "initial value of x"),
        Variable("u", "input", 0.0, "m/s", "rate input"),
        Variable("y", "output", 0.0, "m/s", "k u", depends_on=("u",)),
        Variable("x", "output", 0.0, "m", "integral of k u"),
    )

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.description = "Toy FMU for the FMI host tests"
        self.x = 0.0

    def setup(self) -> None:
        self.x = float(self.values["x0"])
        self.values["x"] = self.x
        self.values["y"] = float(np.multiply(self.values["k"], self.values["u"]))
        self.log(
            f"toy-env numpy={os.path.realpath(np.__file__)} os={os.path.realpath(os.__file__)} "
            f"prefix={sys.prefix} libpython={_libpython()}"
        )

    def step(self, t: float, h: float) -> None:
        rate = float(np.multiply(self.values["k"], self.values["u"]))
        self.x = self.x + rate * h
        self.values["x"] = self.x
        self.values["y"] = rate
