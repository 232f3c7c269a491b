"""The co-simulation algorithms: how a base step advances the components and moves values.

An `Algorithm` owns the value transfer (`connect(transfer)`: a `harness.master.transfer.Transfer`),
is set up by the execution (`setup(clock)`: it computes `order`, binds its coupling and makes its
per-step plan) and then advances every due component in `step(k)`, from t_k to t_{k+1} (the step
API, `harness.master.protocols.AlgorithmProtocol`). It moves values with two operations: "pull" sets
the connected inputs of a component (its `Coupling` decides from what), "publish"
(`Transfer.publish`) reads the component's outputs into its published buffers.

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
later components of the same sweep see it, was measured too and is not used: no gain on the force
scheme, a larger error on the rate scheme; README "The co-simulation against a monolithic
reference" has the measured errors of the modes in use.)

A component with decimation N steps at base steps k with k % N == 0, from t_k over N*h, and
publishes at the end of its step, i.e. during base step k with (k + 1) % N == 0.

Coupling: what an input receives when it is pulled (`harness.master.couplings`). `ZeroOrderHold`
(an algorithm's default when built without one) copies the published source outputs, then the
overrides (`Transfer.pull`); the extrapolating and interpolating ones (midpoint, quadratic and their
variants) keep a history of published values. The algorithm binds its coupling once in `setup`
(`Coupling.bind(transfer, self)`, the algorithm being the coupling's `Schedule`) and follows the
pull protocol (`harness.master.protocols.Pulls`): `commence(k)` at the start of step k, then each
component's pull. `harness.run` picks the coupling from `--coupling` ("auto": the midpoint).
"""

from __future__ import annotations

from harness.master.couplings import Coupling, ZeroOrderHold
from harness.master.graph import feedthrough_order, gauss_seidel_order
from harness.master.protocols import Clock, Pulls
from harness.master.transfer import Transfer

#: "resolve": feed-through outputs re-read at every communication point; "off": only after doStep
FEEDTHROUGH_MODES = ("resolve", "off")
DEFAULT_FEEDTHROUGH = "resolve"


class Algorithm:
    """Base: `connect(transfer)`; `setup(clock)` computes `order` and the plan; `step(k)` advances
    every due component.

    The per-step plan: per component in `order`, (pull, do_step, publish, decimation), each a call
    bound once (pull from the coupling's `Pulls.pull_of`, do_step the component's, publish the
    transfer's); `commence(k)` of the coupling, if any, starts each step; `uniform` when no
    component is decimated (no modulo per step)."""

    name = "algorithm"

    def __init__(self, coupling: Coupling | None = None, feedthrough: str = DEFAULT_FEEDTHROUGH) -> None:
        if feedthrough not in FEEDTHROUGH_MODES:
            raise ValueError(f"unknown feedthrough {feedthrough!r} (one of {', '.join(FEEDTHROUGH_MODES)})")
        self.order: list[str] = []
        self.transfer: Transfer | None = None
        self.pulls: Pulls | None = None  # the bound coupling (`setup`)
        self.coupling = coupling or ZeroOrderHold()
        self.feedthrough = feedthrough

    def connect(self, transfer: Transfer) -> None:
        """Own `transfer` (the components, their connections, overrides and decimation)."""
        self.transfer = transfer

    def sees_stepped(self, source: str, destination: str) -> bool:
        """Whether `destination` pulls after `source` published its step-end values (`Schedule`)."""
        return False

    def setup(self, clock: Clock) -> None:
        transfer = self.transfer
        if transfer is None:
            raise RuntimeError("the algorithm has no transfer: connect(transfer) first")
        self.order = self._order(transfer)
        self.pulls = pulls = self.coupling.bind(transfer, self)
        self._commence = pulls.commence
        ports = transfer.ports
        self._plan = [
            (pulls.pull_of(name), ports[name].slave.do_step, ports[name].publish, ports[name].decimation)
            for name in self.order
        ]
        self._uniform = all(n == 1 for *_, n in self._plan)
        self._start, self._h = clock.start_time, clock.step_size
        resolved = (feedthrough_order(transfer.slaves, transfer.connections)
                    if self.feedthrough == "resolve" else [])
        self._resolved = [(ports[n].pull, ports[n].publish, ports[n].decimation) for n in resolved]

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

    def _order(self, transfer: Transfer) -> list[str]:
        """The stepping order: declaration order."""
        return [s.name for s in transfer.slaves]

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

    def _order(self, transfer: Transfer) -> list[str]:
        order = gauss_seidel_order(transfer.slaves, transfer.connections)
        self._position = {n: i for i, n in enumerate(order)}
        return order

    def sees_stepped(self, source: str, destination: str) -> bool:
        return self._position[source] < self._position[destination]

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
