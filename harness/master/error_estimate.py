"""Local error estimates of a macro step over the coupled signals, and their norm.

The coupled signals: every Real output that feeds a connection (one entry per output, however many
inputs it feeds), in `Execution.joint("Real")` order.

Norm (`SignalScale.norm`): the weighted RMS sqrt(mean_i (e_i / (atol_i + rtol |y_i|))^2) with
rtol = the tolerance and atol_i = tolerance * nominal_i. The nominal size of a signal is the larger
of |its value after initialisation| and the floor of its unit (`UNIT_FLOOR`: the smallest size a
quantity of that unit has in a run of this kind: 0.1 m, 0.1 rad, 1 kN, 1 MPa, ...; 1 for a unit
not listed), so a signal that starts at zero (a velocity, a force command) is not held to an
absolute error of zero. A step is accepted when the norm is at most 1.

Estimates:

* the coupling defect (`defect`): e_i = y_i(t_{n+1}) - P_i(t_{n+1}), the output published at the
  end of the step against the line through its last two accepted values extrapolated to that time
  (what a first-order coupling predicts; the midpoint coupling sets the mean of that line over the
  step). No extra step. Across a known time event (an event in (t_{n-1}, t_n]) the line is not
  defined and the prediction is the held value y_i(t_n); on the first step too.
* step doubling (`doubling`, Richardson): the step of h and, from the same saved state, two steps
  of h/2; e_i = y_i(h/2, h/2) - y_i(h) (a first-order scheme: the error of the two half steps is
  about this difference); the two half steps are kept.

Both scale with h^2 on smooth signals. The adaptive master takes the norm per unit step (times
the first step / h, `harness.master.adaptive`): the local errors of a first-order scheme add up
over 1/h steps, so the global error then follows the tolerance (`StepController.order` 1). A
restart (the first step, the first after a time event) has no line through two points of one law:
there the master doubles the step even under `defect`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from harness.master.execution import Execution

ESTIMATES = ("defect", "doubling")
DEFAULT_ESTIMATE = "defect"

#: the smallest nominal size of a signal by unit (SI); units not listed: 1
UNIT_FLOOR: dict[str, float] = {
    "m": 0.1,
    "rad": 0.1,
    "m/s": 0.1,
    "rad/s": 0.1,
    "m/s2": 1.0,
    "N": 1e3,
    "N.m": 1e3,
    "Pa": 1e6,
    "A": 1e-3,
    "m3/s": 1e-4,
    "1": 1.0,
}


def coupled_indices(execution: Execution) -> np.ndarray:
    """Positions in `joint("Real")` of every Real output that feeds a connection, ascending."""
    found = set()
    for c in execution.connections:
        info = execution.by_name[c.src].variables[c.src_var]
        if info.type == "Real":
            found.add(execution.joint_index(c.src, c.src_var))
    return np.array(sorted(found), dtype=np.intp)


def coupled_names(execution: Execution, index: np.ndarray) -> list[str]:
    """`component.variable` of each position of `index` in `joint("Real")`."""
    names = {}
    for c in execution.connections:
        if execution.by_name[c.src].variables[c.src_var].type == "Real":
            names[execution.joint_index(c.src, c.src_var)] = f"{c.src}.{c.src_var}"
    return [names[int(i)] for i in index]


class SignalScale:
    """The weights of the norm (module text) of the signals at `index` of `joint("Real")`."""

    def __init__(self, execution: Execution, index: np.ndarray, tolerance: float) -> None:
        if not tolerance > 0:
            raise ValueError(f"the tolerance must be positive, got {tolerance}")
        self.tolerance = tolerance
        units = []
        by_index = {}
        for c in execution.connections:
            info = execution.by_name[c.src].variables[c.src_var]
            if info.type == "Real":
                by_index[execution.joint_index(c.src, c.src_var)] = info.unit
        units = [by_index[int(i)] for i in index]
        first = np.abs(execution.joint("Real")[index])
        floor = np.array([UNIT_FLOOR.get(u or "1", 1.0) for u in units])
        self.nominal = np.maximum(np.where(np.isfinite(first), first, 0.0), floor)
        self.atol = tolerance * self.nominal
        self.units = units

    def norm(self, error: np.ndarray, y_old: np.ndarray, y_new: np.ndarray) -> float:
        """The weighted RMS of `error` (inf if anything is not finite)."""
        if len(error) == 0:
            return 0.0
        size = np.maximum(np.abs(y_old), np.abs(y_new))
        with np.errstate(invalid="ignore", over="ignore"):
            ratio = error / (self.atol + self.tolerance * size)
            value = float(np.sqrt(np.mean(ratio * ratio)))
        return value if np.isfinite(value) else float("inf")

    def worst(self, error: np.ndarray, y_old: np.ndarray, y_new: np.ndarray, names: Sequence[str]) -> str:
        """The signal with the largest weighted error (for diagnostics)."""
        size = np.maximum(np.abs(y_old), np.abs(y_new))
        ratio = np.abs(error) / (self.atol + self.tolerance * size)
        return names[int(np.nanargmax(ratio))] if len(ratio) else ""


def defect(
    y_new: np.ndarray, t_new: float, history: Sequence[tuple[float, np.ndarray]], linear: bool
) -> np.ndarray:
    """y_new - the prediction at t_new from the accepted points `history` (oldest first, the last is
    the start of the step): the line through the last two (`linear`), else the held last value."""
    t_n, y_n = history[-1]
    if not linear or len(history) < 2:
        return y_new - y_n
    t_p, y_p = history[-2]
    return y_new - (y_n + (y_n - y_p) * ((t_new - t_n) / (t_n - t_p)))
