"""Step-size control of the adaptive master: the time grid its steps lie on and the controller.

Time grid (`StepGrid`): every communication point of an adaptive run is t0 + N*q for an integer N
(never a running sum), q = the first step / `QUANTA_PER_STEP` (a power of two, so a step of
exactly the first step is `QUANTA_PER_STEP` quanta and its times are those of the fixed-step run at
that step, bit for bit). A step is a whole number of quanta between the minimum and maximum step.

Controller (`StepController`): the error estimate `err` of a step is a weighted RMS normalised to
the tolerance (`harness.master.error_estimate`): accepted when err <= 1. The next step is
h * clamp(safety * err^(-1/order), shrink, grow) (elementary, "I"), or with `pi` (the adaptive
master's default) h * safety * err^(-0.7/order) * err_prev^(0.4/order) (Gustafsson's PI form, which
damps the accept-grow-reject cycle at a stability limit), clamped the same way; a rejection uses
the elementary form; after a rejection the next step does not grow. `order` is the power of h the
estimate scales with: 1 for both estimates here, taken per unit step (`error_estimate`: the coupling
defect of a linear extrapolation and the step-doubling difference scale with h^2, divided by h).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from harness.master.timegrid import first_index_at_or_after, grid_index

#: the controllers: Gustafsson's PI form, the elementary one
STEP_CONTROLLERS = ("pi", "i")
#: quanta per first step (a power of two: exact scaling in binary floating point)
QUANTA_PER_STEP = 1024


@dataclass(frozen=True)
class StepGrid:
    """The times t0 + N*q; steps and limits in whole quanta."""

    t0: float
    quantum: float

    @classmethod
    def for_first_step(cls, t0: float, first_step: float) -> StepGrid:
        return cls(t0, first_step / QUANTA_PER_STEP)

    def time(self, n: int) -> float:
        return self.t0 + n * self.quantum

    def quanta_at_or_after(self, t: float) -> int:
        """The first grid point at or after t (a point on the grid by the host's time rule,
        `harness.master.timegrid`, counts as at t)."""
        return first_index_at_or_after(t, self.t0, self.quantum)

    def quanta_of(self, h: float, up: bool = False) -> int:
        """A step length in quanta: rounded down (up with `up`), exact when h is a whole number of
        quanta by the time rule (`harness.master.timegrid`)."""
        k = grid_index(h, 0.0, self.quantum)
        if k is not None:
            return k
        x = h / self.quantum
        return math.ceil(x) if up else math.floor(x)


@dataclass
class StepController:
    """The next step from the error of the last one (see the module text)."""

    safety: float = 0.8
    grow: float = 2.0
    shrink: float = 0.2
    order: float = 2.0
    pi: bool = False
    _err_prev: float = 1.0
    _rejected: bool = False

    def factor(self, err: float, accepted: bool) -> float:
        """The factor on the step just tried (err: its normalised error; accepted: err <= 1)."""
        if not math.isfinite(err):
            fac = self.shrink
        elif err <= 0.0:
            fac = self.grow
        elif self.pi and accepted:
            fac = self.safety * err ** (-0.7 / self.order) * self._err_prev ** (0.4 / self.order)
        else:
            fac = self.safety * err ** (-1.0 / self.order)
        fac = min(self.grow, max(self.shrink, fac))
        if accepted:
            if self._rejected:
                fac = min(fac, 1.0)
            self._err_prev = max(err, 1e-4) if math.isfinite(err) else 1.0
        self._rejected = not accepted
        return fac


def next_quanta(wanted: int, remaining: int, smallest: int) -> int:
    """The step (quanta) to take towards a time `remaining` quanta ahead that must be hit: `wanted`
    if it leaves at least a whole step; the rest if that fits in `wanted`; else half the way, so
    that no sliver step is left before the time (never below `smallest` unless the rest is)."""
    if remaining <= wanted:
        return remaining
    if remaining < 2 * wanted:
        return max(min(smallest, remaining), (remaining + 1) // 2)
    return wanted
