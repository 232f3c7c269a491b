"""The co-simulation algorithms: how a base step advances the components and moves values.

An `Algorithm` is set up by the execution (`setup(execution)`: it computes `order`) and then
advances every due component in `step(k)`, from t_k to t_{k+1}. It moves values with two
operations: "pull" sets the connected inputs of a component (its `Coupling` decides from what),
"publish" (`Execution.publish`) reads the component's outputs into its published buffers.

* Jacobi: for every due component in declaration order: pull, do_step; then publish every
  component whose step ends at t_{k+1}. Every component steps on the values of t_k.
* Gauss-Seidel: for each component in the Gauss-Seidel order (`harness.master.graph`): if due,
  pull and do_step; if its step ends at t_{k+1}, publish. A component later in the order sees the
  t_{k+1} outputs of the earlier ones.

Feed-through resolution (`feedthrough="resolve"`, the default): at the end of base step k, every
component with direct feed-through (an output depending directly on a connected input,
`graph.feedthrough_order`) whose step ends at t_{k+1} gets its inputs set from the published t_{k+1}
values (held, then the overrides) and its outputs re-read, in the Gauss-Seidel order (a chain of
such components resolves from its start). A static law (a controller, a contact) then publishes the
law at t_{k+1} for its inputs at t_{k+1}, as FMI 2.0 direct dependencies mean, instead of what its
doStep computed from the inputs it stepped on; the observers record these, and the next step's
couplings start from them. Without it (`feedthrough="off"`, libcosim's and Ecos's fixed-step
masters) such an output lags its inputs by a step under Jacobi (a step of delay in every control
loop), and under Gauss-Seidel with an averaging coupling it is the law at the step average its
doStep saw. (Re-reading under Gauss-Seidel right after the component's own publish, so that the
later components of the same sweep see it, was measured too: no change on the force scenarios, the
rate scheme's error at 1e-3 s 4.8 -> 8.5 um.)

A component with decimation N steps at base steps k with k % N == 0, from t_k over N*h, and
publishes at the end of its step, i.e. during base step k with (k + 1) % N == 0.

Coupling: what an input receives when it is pulled. `ZeroOrderHold` (an algorithm's default when
built without one) copies the published source outputs, then the manipulators' overrides
(`Execution.pull`). The extrapolating and interpolating couplings (`harness/coupling.py`:
midpoint, quadratic and their variants) are `Coupling` subclasses whose `bind` returns their own
pull function; they keep a history of published values and read the current base step from
`execution.k` (equal to k during `step(k)`). The algorithms take one as `coupling=`;
`harness.run` picks it from `--coupling` ("auto": the midpoint for both algorithms).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import TYPE_CHECKING

from harness.master.graph import feedthrough_order, gauss_seidel_order

if TYPE_CHECKING:
    from harness.master.execution import Execution


#: "resolve": feed-through outputs re-read at every communication point; "off": only after doStep
FEEDTHROUGH_MODES = ("resolve", "off")
DEFAULT_FEEDTHROUGH = "resolve"


class Coupling:
    """How inputs are set from the published outputs; `bind` returns pull(component name)."""

    name = "coupling"

    def bind(self, execution: Execution) -> Callable[[str], None]:  # pragma: no cover - abstract
        raise NotImplementedError


class ZeroOrderHold(Coupling):
    """Inputs hold the last published outputs (then the overrides): `Execution.pull` itself."""

    name = "zero-order-hold"

    def bind(self, execution: Execution) -> Callable[[str], None]:
        return execution.pull


class Algorithm:
    """Base: `setup(execution)` computes `order`; `step(k)` advances every due component.

    `setup` also makes the per-step plan: per component in `order`, (pull, do_step, publish,
    decimation) with pull a call without arguments (the component's own `pull_inputs` when the
    coupling is the plain `Execution.pull`; else `pull.component(name)` when the coupling's pull
    offers one -- then `pull.commence(k)`, if it has one, is called at the start of step k -- else
    the coupling's pull bound to the name) and do_step and publish bound once; `uniform` when no
    component is decimated (no modulo per step)."""

    name = "algorithm"

    def __init__(self, coupling: Coupling | None = None, feedthrough: str = DEFAULT_FEEDTHROUGH) -> None:
        if feedthrough not in FEEDTHROUGH_MODES:
            raise ValueError(f"unknown feedthrough {feedthrough!r} (one of {', '.join(FEEDTHROUGH_MODES)})")
        self.order: list[str] = []
        self.execution: Execution | None = None
        self.coupling = coupling or ZeroOrderHold()
        self.feedthrough = feedthrough

    def setup(self, execution: Execution) -> None:
        self.execution = execution
        self.order = self._order(execution)
        self._pull = pull = self.coupling.bind(execution)
        if pull == execution.pull:
            component_pull = lambda name: execution.wiring[name].pull_inputs  # noqa: E731
        else:
            component_pull = getattr(pull, "component", None) or partial(partial, pull)
        # the pulls of `pull.component` expect `pull.commence(k)` at the start of step k
        self._commence = getattr(pull, "commence", None) if hasattr(pull, "component") else None
        self._plan = [
            (
                component_pull(name),
                execution.wiring[name].slave.do_step,
                execution.wiring[name].publish,
                execution.wiring[name].decimation,
            )
            for name in self.order
        ]
        self._uniform = all(n == 1 for *_, n in self._plan)
        self._start, self._h = execution.start_time, execution.step_size
        wiring = execution.wiring
        resolved = (feedthrough_order(execution.slaves, execution.connections)
                    if self.feedthrough == "resolve" else [])
        self._resolved = [(wiring[n].pull_inputs, wiring[n].publish, wiring[n].decimation) for n in resolved]

    def set_step(self, start: float, h: float) -> None:
        """The times of the next `step(k)` calls: from start + k*h over h (set at `setup` to the
        execution's; the adaptive master, `harness.master.adaptive`, sets them per macro step)."""
        self._start, self._h = start, h

    def resolve_feedthrough(self, k: int) -> None:
        """End of base step k: the feed-through components whose step ends at t_{k+1} re-read on the
        t_{k+1} inputs (held, then the overrides), in the Gauss-Seidel order."""
        for pull, publish, n in self._resolved:
            if n == 1 or (k + 1) % n == 0:
                pull()
                publish()

    def _order(self, execution: Execution) -> list[str]:
        """The stepping order: declaration order."""
        return [s.name for s in execution.slaves]

    def step(self, k: int) -> None:  # pragma: no cover - abstract
        raise NotImplementedError


class Jacobi(Algorithm):
    """Every due component steps on the values published at t_k; then the finished ones publish."""

    name = "jacobi"

    def step(self, k: int) -> None:
        h = self._h
        t = self._start + k * h
        plan = self._plan
        if self._commence is not None:
            self._commence(k)
        if self._uniform:
            for pull, do_step, _publish, _n in plan:
                pull()
                do_step(t, h)
            for _pull, _do_step, publish, _n in plan:
                publish()
            self.resolve_feedthrough(k)
            return
        for pull, do_step, _publish, n in plan:
            if k % n == 0:
                pull()
                do_step(t, n * h)
        for _pull, _do_step, publish, n in plan:
            if (k + 1) % n == 0:
                publish()
        self.resolve_feedthrough(k)


class GaussSeidel(Algorithm):
    """Components step in the Gauss-Seidel order, each on the newest published values."""

    name = "gauss-seidel"

    def _order(self, execution: Execution) -> list[str]:
        return gauss_seidel_order(execution.slaves, execution.connections)

    def step(self, k: int) -> None:
        h = self._h
        t = self._start + k * h
        if self._commence is not None:
            self._commence(k)
        if self._uniform:
            for pull, do_step, publish, _n in self._plan:
                pull()
                do_step(t, h)
                publish()
            self.resolve_feedthrough(k)
            return
        for pull, do_step, publish, n in self._plan:
            if n == 1:
                pull()
                do_step(t, h)
                publish()
                continue
            if k % n == 0:
                pull()
                do_step(t, n * h)
            if (k + 1) % n == 0:
                publish()
        self.resolve_feedthrough(k)


ALGORITHMS: dict[str, type[Algorithm]] = {"gauss-seidel": GaussSeidel, "jacobi": Jacobi}
