"""Physical-plausibility guards: an observer that stops a run whose state cannot be physical.

Checked at every communication point, before the recorder samples it (so the CSV keeps exactly
the rows before the bad point; the guard is the first observer):

* every published Real output is finite (NaN, inf: the culprit is the first component in the
  algorithm's order with non-finite outputs and finite inputs, `Execution.nonfinite_culprit`);
* every limb stays within its stroke: for each component with an input `L` connected from another
  component's output and the stroke parameters `b1`, `b2` (the HydraulicActuator: L in
  [b2, b1 + b2]), the connected length may leave the stroke by at most the end-stop penetration at
  which the stop would push back with ten times the largest force the cylinder can produce,
  `10 ps max(A1, A2) / k_stop` (2 cm with the reference parameters). A co-simulation that drives a
  limb further (a too large step, an unstable coupling) has left the reachable range: the master
  stops, naming the actuator, the time and the length.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from harness.errors import HarnessError, StepFailedError
from harness.master.protocols import Connection, ObservedExecution, VarInfo

#: The end stop may be penetrated until it pushes back with this multiple of the largest cylinder force.
STOP_FORCE_FACTOR = 10.0


@dataclass(frozen=True)
class StrokeRule:
    """`component.L` (fed by `source.source_var`) must stay in [low, high] (m)."""

    component: str
    source: str
    source_var: str
    low: float
    high: float
    stroke: tuple[float, float]


def stroke_rules(
    variables: Mapping[str, Mapping[str, VarInfo]],
    parameters: Mapping[str, Sequence[tuple[str, object]]],
    connections: Sequence[Connection],
) -> list[StrokeRule]:
    """The stroke rules of a system: `variables` by component, the bound `parameters` (later wins)."""
    rules = []
    for c in connections:
        comp_vars = variables.get(c.dst, {})
        if c.dst_var != "L" or not {"b1", "b2", "k_stop", "ps", "A1", "A2"} <= set(comp_vars):
            continue
        value = {n: v.start for n, v in comp_vars.items()}
        value.update(dict(parameters.get(c.dst, ())))
        try:
            b1, b2, k_stop, ps, a1, a2 = (float(value[n]) for n in ("b1", "b2", "k_stop", "ps", "A1", "A2"))
        except (TypeError, ValueError):
            continue
        if not all(math.isfinite(x) for x in (b1, b2, k_stop, ps, a1, a2)) or k_stop <= 0:
            continue  # the component refuses such parameters itself
        margin = STOP_FORCE_FACTOR * ps * max(a1, a2) / k_stop
        rules.append(StrokeRule(c.dst, c.src, c.src_var, b2 - margin, b1 + b2 + margin, (b2, b1 + b2)))
    return rules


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
    overflow or floating-point warning), and a range test of each limb length (one `take` of the
    lengths; `python bench/overhead.py --guard`)."""

    def __init__(self, rules: Sequence[StrokeRule] = ()) -> None:
        self.rules = list(rules)
        self._ex: ObservedExecution | None = None
        self._resolved = False
        self._finite_test = None
        self._limb_index = np.zeros(0, dtype=np.intp)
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
                raise HarnessError(f"limb length {rule.source}.{rule.source_var} is not a Real",
                                   element=rule.component)
            index.append(ex.joint_index(rule.source, rule.source_var))
        self._limb_index = np.array(index, dtype=np.intp)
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
            limbs = self._take(self._limb_index).tolist()
            for value, (low, high) in zip(limbs, self._bounds, strict=True):
                if not low <= value <= high:
                    self._beyond(t, limbs)

    def _beyond(self, t: float, limbs: list[float]) -> None:
        for rule, L in zip(self.rules, limbs, strict=True):
            if not rule.low <= L <= rule.high:
                raise StepFailedError(
                    rule.component, t,
                    f"limb length {rule.source}.{rule.source_var} = {L:.6g} m is beyond the stroke "
                    f"[{rule.stroke[0]:.6g}, {rule.stroke[1]:.6g}] m by more than the end stops allow: "
                    "the state left the reachable range (step too large or coupling unstable?)",
                )

    def _nonfinite(self, t: float) -> None:
        culprit = self._ex.nonfinite_culprit()
        if culprit is not None:
            name, bad = culprit
            raise StepFailedError(name, t, f"outputs not finite: {', '.join(bad)}")

    def finish(self) -> None:
        pass
