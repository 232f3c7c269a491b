"""One reference case: a fixed input sequence on a uniform grid and the parameters it runs with."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Case:
    """`inputs(t)` gives each Real input's value held over [t, t + h) (a master's zero-order hold:
    doStep(t, h) with the inputs of t); output row k is the FMU's outputs at t_k = k h with the
    inputs of t_k set (row 0: after initialisation). `parameters` are set in initialisation mode
    (start values otherwise)."""

    model: str
    h: float
    n_steps: int
    parameters: Mapping[str, float | int | bool] = field(default_factory=dict)
    inputs: Callable[[float], Mapping[str, float]] = lambda t: {}
    #: per output: the absolute tolerance of the comparison (why: in the model's result.py)
    tolerance: Mapping[str, float] = field(default_factory=dict)

    @property
    def time(self) -> np.ndarray:
        """t_k = k h (from the integer counter, as the master)."""
        return np.arange(self.n_steps + 1) * self.h

    def input_table(self) -> dict[str, np.ndarray]:
        """Every input at every grid time (the last row: the inputs of no step, kept for the plot)."""
        rows = [self.inputs(float(t)) for t in self.time]
        return {name: np.array([r[name] for r in rows], dtype=float) for name in rows[0]} if rows[0] else {}
