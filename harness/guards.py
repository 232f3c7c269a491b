"""Plausibility guard: an observer that stops a run whose state cannot be physical.

Checked at every communication point, before the recorder samples it (so the output keeps exactly
the rows before the bad point; the guard is the first observer):

* every published Real output is finite (NaN, inf: the culprit is the first component in the
  algorithm's order with non-finite outputs and finite inputs, `nonfinite_culprit`);
* every `RangeRule`: a connected Real input stays within [low, high]. The rules come from the
  host plug-ins (`harness.plugins`; the Stewart platform's: every limb within its stroke widened by
  the end-stop penetration, `harness.plugins.stewart`). A co-simulation that drives the value
  further (a too large step, an unstable coupling) has left the reachable range: the master stops,
  naming the component, the time, the source and the value.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from harness.errors import HarnessError, StepFailedError
from harness.master.protocols import ObservedExecution


@dataclass(frozen=True)
class RangeRule:
    """The input of `component` fed by `source.source_var` must stay in [low, high]; `stroke` is
    its nominal range (shown in the message), `quantity` / `unit` / `why` word the message."""

    component: str
    source: str
    source_var: str
    low: float
    high: float
    stroke: tuple[float, float]
    quantity: str = "input"
    unit: str = ""
    range_name: str = "range"
    why: str = ("by more than its margin: the state left the reachable range (step too large or "
                "coupling unstable?)")


#: The rule's earlier name.
StrokeRule = RangeRule


def _all_finite(values: np.ndarray):
    """A call without arguments: True when every entry of `values` (as it is then) is finite."""
    flags = np.zeros(len(values), dtype=bool)
    isfinite, all_true = np.isfinite, np.logical_and.reduce

    def test() -> bool:
        return bool(all_true(isfinite(values, out=flags)))

    return test


class PlausibilityGuard:
    """Observer (attach it first): raises StepFailedError at the first implausible point.

    Per point: `isfinite` of the joint array of every published Real output (`Execution.joint`)
    into a ready buffer and its `logical_and` reduction (two ufunc calls: no arithmetic, so no
    overflow or floating-point warning), and a range test of each ruled input (one `take` of the
    values; `python bench/overhead.py --guard`)."""

    def __init__(self, rules: Sequence[RangeRule] = ()) -> None:
        self.rules = list(rules)
        self._ex: ObservedExecution | None = None
        self._resolved = False
        self._finite_test = None
        self._value_index = np.zeros(0, dtype=np.intp)
        self._take = None
        self._bounds: list[tuple[float, float]] = []

    def attach(self, execution: ObservedExecution) -> None:
        self._ex = execution
        self._resolved = False

    def _resolve(self) -> None:
        ex = self._ex
        reals = ex.joint("Real")
        self._finite_test = _all_finite(reals) if len(reals) else None
        index = []
        for rule in self.rules:
            if ex.output_type(rule.source, rule.source_var) != "Real":
                raise HarnessError(f"{rule.quantity} {rule.source}.{rule.source_var} is not a Real",
                                   element=rule.component)
            index.append(ex.joint_index(rule.source, rule.source_var))
        self._value_index = np.array(index, dtype=np.intp)
        self._take = reals.take
        self._bounds = [(r.low, r.high) for r in self.rules]
        self._resolved = True

    def sample(self, k: int, t: float) -> None:
        if not self._resolved:
            self._resolve()
        finite_test = self._finite_test
        if finite_test is None:
            return
        if not finite_test():
            self._nonfinite(t)
        if self._bounds:
            values = self._take(self._value_index).tolist()
            for value, (low, high) in zip(values, self._bounds, strict=True):
                if not low <= value <= high:
                    self._beyond(t, values)

    def _beyond(self, t: float, values: list[float]) -> None:
        for rule, value in zip(self.rules, values, strict=True):
            if not rule.low <= value <= rule.high:
                low, high = rule.stroke
                raise StepFailedError(
                    rule.component, t,
                    f"{rule.quantity} {rule.source}.{rule.source_var} = {value:.6g} {rule.unit} is beyond "
                    f"the {rule.range_name} [{low:.6g}, {high:.6g}] {rule.unit} {rule.why}",
                )

    def _nonfinite(self, t: float) -> None:
        culprit = self._ex.nonfinite_culprit()
        if culprit is not None:
            name, bad = culprit
            raise StepFailedError(name, t, f"outputs not finite: {', '.join(bad)}")

    def finish(self) -> None:
        pass
