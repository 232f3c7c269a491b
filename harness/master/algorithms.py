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
rate scheme's error at 1e-3 s 4.8 -> 8.5 um; README "Accuracy".)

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
    """Base: `setup(execution)` computes `order`; `step(k)` advances every due component."""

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
        self._pull = self.coupling.bind(execution)
        ex = execution
        self._entries = [(name, ex.wiring[name].slave, ex.wiring[name].decimation) for name in self.order]
        resolved = feedthrough_order(ex.slaves, ex.connections) if self.feedthrough == "resolve" else []
        self._resolved = [(name, ex.wiring[name].decimation) for name in resolved]

    def resolve_feedthrough(self, k: int) -> None:
        """End of base step k: the feed-through components whose step ends at t_{k+1} re-read on the
        t_{k+1} inputs, in the Gauss-Seidel order."""
        ex = self.execution
        for name, n in self._resolved:
            if (k + 1) % n == 0:
                ex.pull(name)
                ex.publish(name)

    def _order(self, execution: Execution) -> list[str]:
        """The stepping order: declaration order."""
        return [s.name for s in execution.slaves]

    def step(self, k: int) -> None:  # pragma: no cover - abstract
        raise NotImplementedError


class Jacobi(Algorithm):
    """Every due component steps on the values published at t_k; then the finished ones publish."""

    name = "jacobi"

    def step(self, k: int) -> None:
        ex = self.execution
        t = ex.start_time + k * ex.step_size
        h = ex.step_size
        pull, publish = self._pull, ex.publish
        for name, slave, n in self._entries:
            if k % n == 0:
                pull(name)
                slave.do_step(t, n * h)
        for name, _slave, n in self._entries:
            if (k + 1) % n == 0:
                publish(name)
        self.resolve_feedthrough(k)


class GaussSeidel(Algorithm):
    """Components step in the Gauss-Seidel order, each on the newest published values."""

    name = "gauss-seidel"

    def _order(self, execution: Execution) -> list[str]:
        return gauss_seidel_order(execution.slaves, execution.connections)

    def step(self, k: int) -> None:
        ex = self.execution
        t = ex.start_time + k * ex.step_size
        h = ex.step_size
        pull, publish = self._pull, ex.publish
        for name, slave, n in self._entries:
            if n == 1:
                pull(name)
                slave.do_step(t, h)
                publish(name)
                continue
            if k % n == 0:
                pull(name)
                slave.do_step(t, n * h)
            if (k + 1) % n == 0:
                publish(name)
        self.resolve_feedthrough(k)


ALGORITHMS: dict[str, type[Algorithm]] = {"gauss-seidel": GaussSeidel, "jacobi": Jacobi}
