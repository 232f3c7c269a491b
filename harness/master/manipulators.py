"""Manipulators: what changes values during a run (scenario events, the runtime input overrides).

A manipulator is told `step_commencing(k, t_k)` before the inputs of communication point k are
set, and changes inputs through `override` / `release` (`harness.master.protocols.ManipulatedExecution`;
an override wins over a connection). Parameters given with `--set` are applied before initialisation
(`harness.run.simulate_prepared`), not by a manipulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from harness.master.protocols import ManipulatedExecution


@dataclass
class InputOverride:
    """Manipulator: set `component.variable` to `value` from `t_start` (until `t_end`, if given)."""

    component: str
    variable: str
    value: float
    t_start: float
    t_end: float | None = None

    def attach(self, execution: ManipulatedExecution) -> None:
        self._ex = execution
        self._active = False
        h = execution.step_size
        self._k_start = math.ceil((self.t_start - execution.start_time) / h - 1e-9)
        self._k_end = (
            None if self.t_end is None else math.ceil((self.t_end - execution.start_time) / h - 1e-9)
        )

    def step_commencing(self, k: int, t: float) -> None:
        on = k >= self._k_start and (self._k_end is None or k < self._k_end)
        if on and not self._active:
            self._ex.override(self.component, self.variable, self.value)
        elif not on and self._active:
            self._ex.release(self.component, self.variable)
        self._active = on
