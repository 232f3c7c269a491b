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
from harness.master import Connection, Execution, VarInfo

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


class PlausibilityGuard:
    """Observer (attach it first): raises StepFailedError at the first implausible point.

    Per point: one concatenation of every published Real output, its sum (finite or not) and a range
    test of each limb length (a few microseconds, `python bench/overhead.py --guard`)."""

    def __init__(self, rules: Sequence[StrokeRule] = ()) -> None:
        self.rules = list(rules)
        self._ex: Execution | None = None
        self._resolved = False
        self._reals: list[np.ndarray] = []
        self._plan: list[tuple[int, float, float]] = []

    def attach(self, execution: Execution) -> None:
        self._ex = execution
        self._resolved = False

    def _resolve(self) -> None:
        ex = self._ex
        names = [n for n, w in ex.wiring.items() if "Real" in w.out_blocks]
        self._reals = [ex.wiring[n].out_blocks["Real"].values for n in names]
        offsets = dict(zip(names, np.cumsum([0, *(len(a) for a in self._reals)]).tolist(), strict=False))
        index = []
        for rule in self.rules:
            w = ex.wiring[rule.source]
            kind, idx = w.out_index[rule.source_var]
            if kind != "Real":
                raise HarnessError(f"limb length {rule.source}.{rule.source_var} is not a Real",
                                   element=rule.component)
            index.append(offsets[rule.source] + idx)
        self._plan = [(i, r.low, r.high) for i, r in zip(index, self.rules, strict=True)]
        self._resolved = True

    def sample(self, k: int, t: float) -> None:
        if not self._resolved:
            self._resolve()
        if not self._reals:
            return
        flat = np.concatenate(self._reals).tolist()  # Python floats: cheaper than numpy for ~100
        if not math.isfinite(sum(flat)):
            self._nonfinite(t)
        for i, low, high in self._plan:
            if not low <= flat[i] <= high:
                self._beyond(t, [flat[j] for j, _, _ in self._plan])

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
