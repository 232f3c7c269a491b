"""The execution: the components, the connections and the time of one co-simulation.

Split after libcosim: an `Execution` owns the components and the time; its `Algorithm`
(`harness.master.algorithms`) owns the value transfer (`harness.master.transfer.Transfer`: the
connections, buffers, overrides, decimation) and steps the components; observers see a read-only
view (`ExecutionView`, `harness.master.protocols.ObservedExecution`); manipulators change inputs
through `override` / `release`. Components are `Slave`s (`harness.master.protocols`).

Time: communication point k is at t_k = t0 + k*h (integer counter `k`, never a running sum). Base
step k advances from t_k to t_{k+1}. A component with decimation N steps at base steps k with
k % N == 0, from t_k over N*h; its outputs are published (made visible to the others and to the
observers) at the end of its step, i.e. during base step k with (k + 1) % N == 0.

Call order:

* `Execution(...)`: the transfer made and given to the algorithm (`algorithm.connect(transfer)`).
* `Execution.initialize()`: observers' `attach(view)` and manipulators' `attach(execution)` (they
  register the variables they watch or override) -> `transfer.build()` (the buffers) ->
  `algorithm.setup(execution)` -> every
  component `setup_experiment` -> `enter_initialization_mode` -> manipulators'
  `step_commencing(0, t0)` -> all outputs published -> repeated passes, in the algorithm's order,
  of (set inputs from the connections, publish outputs) until a pass changes no output ->
  `exit_initialization_mode` -> all outputs published -> observers' `sample(0, t0)`.
* base step k (k = 0, 1, ...): manipulators' `step_commencing(k, t_k)` (k >= 1; k = 0 ran in
  initialization) -> `algorithm.step(k)` (its last act: the feed-through components re-read on the
  t_{k+1} values, unless `feedthrough="off"`) -> `k` becomes k + 1 -> observers' `sample(k + 1, t_{k+1})`.
* `Execution.terminate()`: observers' `finish()` -> every component `terminate` and `free`.

Inside `algorithm.step(k)`, "pull" and "publish" are the transfer's (`harness.master.transfer`).

Failures: a component's call that fails raises `StepFailedError` naming it; when its message
names one of the component's connected inputs, the master adds where that input came from
(`L = 99.9 from platform.L[1]`). In initialisation the
component named is the first (in the algorithm's order) whose published Real outputs are not
finite although its connected inputs are, if there is one: a component that leaves NaN outputs
is the culprit, not the one downstream that then fails on them. Between base steps the master
checks for a signal (`harness.signals`) and stops there.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from harness import signals
from harness.errors import HarnessError, StepFailedError
from harness.master import timegrid
from harness.master.algorithms import Algorithm, GaussSeidel
from harness.master.protocols import Connection, Manipulator, Observer, Slave, VarInfo
from harness.master.transfer import Transfer


class Execution:
    """Components + a fixed base step + the algorithm that owns their transfer; see the module
    docstring for the call order.

    `connections` are taken as they are when they are `CheckedConnections` (the validator's
    result, `harness.validate.check_connections`); plain connections are checked against the
    components first by the same rules (`harness.master.connections`).
    """

    def __init__(
        self,
        slaves: Sequence[Slave],
        connections: Sequence[Connection],
        step: float,
        start: float = 0.0,
        algorithm: Algorithm | None = None,
        decimation: Mapping[str, int] | None = None,
        max_init_passes: int = 100,
    ) -> None:
        if not (step > 0 and math.isfinite(step)):
            raise HarnessError(f"the step must be positive and finite, got {step}", element="step")
        transfer = Transfer(slaves, connections, decimation)
        self.slaves = transfer.slaves
        self.by_name = transfer.by_name
        self.connections = transfer.connections
        self.step_size = float(step)
        self.start_time = float(start)
        self.algorithm = algorithm or GaussSeidel()
        self.algorithm.connect(transfer)
        self.max_init_passes = max_init_passes
        self.observers: list[Observer] = []
        self.manipulators: list[Manipulator] = []
        self.view = ExecutionView(self)
        self.k = 0

    @property
    def transfer(self) -> Transfer:
        """The value transfer, owned by the algorithm."""
        return self.algorithm.transfer

    # ---------------------------------------------------------------- configuration
    def add_observer(self, observer: Observer) -> None:
        self.observers.append(observer)

    def add_manipulator(self, manipulator: Manipulator) -> None:
        self.manipulators.append(manipulator)

    def time(self, k: int) -> float:
        """t_k = t0 + k*h."""
        return self.start_time + k * self.step_size

    def watch(self, component: str, variable: str) -> None:
        """Register a numeric variable to observe (`Transfer.watch`); call in `attach`."""
        self.transfer.watch(component, variable)

    def watched_arrays(self, component: str, variable: str) -> tuple[np.ndarray, int]:
        """(array, index) of a watched variable after initialization (`Transfer.watched`)."""
        return self.transfer.watched(component, variable)

    def refresh_probes(self) -> None:
        """Read the watched non-output variables from the components (read-only FMI get calls)."""
        self.transfer.refresh_probes()

    def override(self, component: str, variable: str, value: float) -> None:
        """Force an input to `value` from now on (wins over a connection) until `release`."""
        self.transfer.override(component, variable, value)

    def release(self, component: str, variable: str) -> None:
        """End an override; a connected input takes the connection's value again at the next pull."""
        self.transfer.release(component, variable)

    def joint(self, kind: str = "Real") -> np.ndarray:
        """Every published output of type `kind` in one array (`Transfer.joint`)."""
        return self.transfer.joint(kind)

    def joint_slice(self, component: str, kind: str = "Real") -> slice:
        return self.transfer.joint_slice(component, kind)

    def joint_index(self, component: str, variable: str) -> int:
        return self.transfer.joint_index(component, variable)

    def pull(self, name: str) -> None:
        """`Transfer.pull`: the connected inputs, then the overrides, written to the component."""
        self.transfer.ports[name].pull()

    def publish(self, name: str) -> None:
        """`Transfer.publish`: the outputs of `name` read into its published buffers."""
        self.transfer.ports[name].publish()

    def published(self, component: str, variable: str) -> float:
        """The current published value of an output that is connected or watched."""
        return self.transfer.published(component, variable)

    # ---------------------------------------------------------------- life cycle
    def initialize(self, stop_time: float | None = None) -> None:
        """Attach observers and manipulators, set up, and initialize with propagation to a fixed point."""
        for o in self.observers:
            o.attach(self.view)
        for m in self.manipulators:
            m.attach(self)
        transfer = self.transfer
        transfer.build()
        self.algorithm.setup(self)
        try:
            self._initialize(transfer, stop_time)
        except StepFailedError as err:
            self._add_provenance(err)
            raise
        self.k = 0
        for o in self.observers:
            o.sample(0, self.start_time)

    def _initialize(self, transfer: Transfer, stop_time: float | None) -> None:
        for s in self.slaves:
            s.setup_experiment(self.start_time, stop_time)
        for s in self.slaves:
            s.enter_initialization_mode()
        for m in self.manipulators:
            m.step_commencing(0, self.start_time)
        ports = transfer.ports
        for s in self.slaves:
            ports[s.name].publish()
        order = self.algorithm.order
        for _ in range(self.max_init_passes):
            changed: list[str] = []
            for name in order:
                port = ports[name]
                before = [b.values.copy() for b in port.outputs.values()]
                port.pull()
                port.publish()
                for old, (kind, block) in zip(before, port.outputs.items(), strict=True):
                    if not np.array_equal(old, block.values, equal_nan=kind == "Real"):
                        changed.append(name)
            if not changed:
                break
        else:
            raise HarnessError(
                f"initialization did not converge in {self.max_init_passes} passes; outputs of "
                f"{', '.join(sorted(set(changed)))} still change (algebraic loop?)",
                element="initialization",
            )
        try:
            for s in self.slaves:
                s.exit_initialization_mode()
        except StepFailedError as err:
            culprit = self.nonfinite_culprit()
            if culprit is not None and culprit[0] != err.component:
                name, variables = culprit
                raise StepFailedError(
                    name, self.start_time, f"outputs not finite after initialisation: {', '.join(variables)} "
                    f"(then {err.component} failed: {err.message})"
                ) from None
            raise
        for s in self.slaves:
            ports[s.name].publish()

    def _add_provenance(self, err: StepFailedError) -> None:
        """Append to `err` where the connected inputs its message names came from."""
        sources = self.transfer.describe_inputs(err.component, mentioned_in=err.message)
        if sources and "(inputs: " not in err.message:
            err.message = f"{err.message} (inputs: {sources})"
            err.args = (err.message,)

    def nonfinite_culprit(self) -> tuple[str, list[str]] | None:
        """(component, its non-finite Real outputs) of the first component in the algorithm's order
        whose published outputs are not finite while its connected inputs are; else of the first with
        non-finite outputs; None when every published output is finite."""
        return self.transfer.nonfinite_culprit(self.algorithm.order)

    def step(self) -> None:
        """One base step from t_k to t_{k+1}."""
        k = self.k
        if k > 0:
            t = self.time(k)
            for m in self.manipulators:
                m.step_commencing(k, t)
        self.algorithm.step(k)
        self.k = k + 1
        t1 = self.time(k + 1)
        for o in self.observers:
            o.sample(k + 1, t1)

    def run(self, n_steps: int) -> None:
        """`n_steps` base steps; a signal received meanwhile stops the run between two steps.

        The body of `step`, with the callables bound once (observers and manipulators are the
        ones present when the run starts)."""
        try:
            self._run(n_steps)
        except StepFailedError as err:
            self._add_provenance(err)
            raise

    def _run(self, n_steps: int) -> None:
        algorithm_step = self.algorithm.step
        commencing = [m.step_commencing for m in self.manipulators]
        samples = [o.sample for o in self.observers]
        start, h = self.start_time, self.step_size
        received = signals.received
        signals.raise_pending()
        for _ in range(n_steps):
            k = self.k
            if k > 0:
                t = start + k * h
                for step_commencing in commencing:
                    step_commencing(k, t)
            algorithm_step(k)
            k += 1
            self.k = k
            t = start + k * h
            for sample in samples:
                sample(k, t)
            if received:
                signals.raise_pending()

    def terminate(self, finish_observers: bool = True) -> None:
        """Observers' finish, then terminate and free every component (errors while freeing ignored)."""
        try:
            if finish_observers:
                for o in self.observers:
                    o.finish()
        finally:
            for s in self.slaves:
                try:
                    s.terminate()
                except HarnessError:
                    pass
                finally:
                    s.free()


class ExecutionView:
    """What observers see of an execution (`harness.master.protocols.ObservedExecution`): the time,
    the variables, `watch` (in `attach`), and the watched and published values as read-only arrays
    (views of the transfer's buffers, updated in place)."""

    __slots__ = ("_ex", "_readonly")

    def __init__(self, execution: Execution) -> None:
        self._ex = execution
        self._readonly: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # id -> (array, its read-only view)

    @property
    def start_time(self) -> float:
        return self._ex.start_time

    @property
    def step_size(self) -> float:
        return self._ex.step_size

    @property
    def k(self) -> int:
        """The communication point the execution is at."""
        return self._ex.k

    def time(self, k: int) -> float:
        return self._ex.time(k)

    def variables(self, component: str) -> Mapping[str, VarInfo]:
        return self._ex.by_name[component].variables

    @property
    def by_name(self) -> Mapping[str, Slave]:
        """The components by name (their `variables`; an observer calls nothing else on them)."""
        return self._ex.by_name

    def watch(self, component: str, variable: str) -> None:
        self._ex.transfer.watch(component, variable)

    def _frozen(self, array: np.ndarray) -> np.ndarray:
        """One read-only view per array (the same object each time: observers may group by it)."""
        known = self._readonly.get(id(array))
        if known is not None and known[0] is array:
            return known[1]
        view = array.view()
        view.flags.writeable = False
        self._readonly[id(array)] = (array, view)
        return view

    def watched_arrays(self, component: str, variable: str) -> tuple[np.ndarray, int]:
        array, index = self._ex.transfer.watched(component, variable)
        return self._frozen(array), index

    def refresh_probes(self) -> None:
        self._ex.transfer.refresh_probes()

    def joint(self, kind: str = "Real") -> np.ndarray:
        return self._frozen(self._ex.transfer.joint(kind))

    def joint_index(self, component: str, variable: str) -> int:
        return self._ex.transfer.joint_index(component, variable)

    def output_type(self, component: str, variable: str) -> str:
        return self._ex.transfer.output_type(component, variable)

    def published(self, component: str, variable: str) -> float:
        return self._ex.transfer.published(component, variable)

    def source_of(self, component: str, variable: str) -> Connection | None:
        return self._ex.transfer.source_of(component, variable)

    def nonfinite_culprit(self) -> tuple[str, list[str]] | None:
        return self._ex.nonfinite_culprit()


def n_steps_for(start: float, stop: float, step: float) -> int:
    """Number of base steps from start to reach stop (`harness.master.timegrid.n_steps`)."""
    return timegrid.n_steps(start, stop, step)
