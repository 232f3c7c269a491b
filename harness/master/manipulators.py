"""Manipulators: what changes values during a run (scenario events, the runtime input overrides).

A manipulator is told `step_commencing(k, t_k)` before the inputs of communication point k are
set, and changes inputs through `override` / `release` (`harness.master.protocols.ManipulatedExecution`;
an override wins over a connection). Parameters given with `--set` are applied before initialisation
(`harness.run.simulate_prepared`), not by a manipulator.
"""

from __future__ import annotations

from dataclasses import dataclass

from harness.master.protocols import ManipulatedExecution
from harness.master.timegrid import first_index_at_or_after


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
        start, h = execution.start_time, execution.step_size
        self._k_start = first_index_at_or_after(self.t_start, start, h)
        self._k_end = None if self.t_end is None else first_index_at_or_after(self.t_end, start, h)

    def step_commencing(self, k: int, t: float) -> None:
        on = k >= self._k_start and (self._k_end is None or k < self._k_end)
        if on and not self._active:
            self._ex.override(self.component, self.variable, self.value)
        elif not on and self._active:
            self._ex.release(self.component, self.variable)
        self._active = on
