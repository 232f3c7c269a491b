"""The execution: the components, the connections and the time of one co-simulation.

Split after libcosim: an `Execution` owns the components, the connections and the time; an
`Algorithm` (`harness.master.algorithms`) steps the components and transfers values; observers
(`harness.master.observers`) only read; manipulators (`harness.master.manipulators`) change
inputs. Components are `Slave`s (`harness.master.protocols`).

Time: communication point k is at t_k = t0 + k*h (integer counter `k`, never a running sum). Base
step k advances from t_k to t_{k+1}. A component with decimation N steps at base steps k with
k % N == 0, from t_k over N*h; its outputs are published (made visible to the others and to the
observers) at the end of its step, i.e. during base step k with (k + 1) % N == 0.

Call order:

* `Execution.initialize()`: observers' and manipulators' `attach(execution)` (they register the
  variables they watch or override) -> buffers built -> `algorithm.setup(execution)` -> every
  component `setup_experiment` -> `enter_initialization_mode` -> manipulators'
  `step_commencing(0, t0)` -> all outputs published -> repeated passes, in the algorithm's order,
  of (set inputs from the connections, publish outputs) until a pass changes no output ->
  `exit_initialization_mode` -> all outputs published -> observers' `sample(0, t0)`.
* base step k (k = 0, 1, ...): manipulators' `step_commencing(k, t_k)` (k >= 1; k = 0 ran in
  initialization) -> `algorithm.step(k)` (its last act: the feed-through components re-read on the
  t_{k+1} values, unless `feedthrough="off"`) -> `k` becomes k + 1 -> observers' `sample(k + 1, t_{k+1})`.
* `Execution.terminate()`: observers' `finish()` -> every component `terminate` and `free`.

Inside `algorithm.step(k)`, "pull" (`Execution.pull`) means: copy the published source outputs
into the component's connected inputs, then apply the manipulators' overrides (an override wins
over a connection), then write them to the component; "publish" (`Execution.publish`) means: read
the component's outputs into its buffers.

Buffers: every published output of one type lives in one joint array (`joint(kind)`, components
in declaration order): a component's output block is a view of its slice, read by the FMU
directly, so publishing is one get call, a pull one `take` per input block, and the guard and
the couplings see every output in one array. The per-step operations are made once at
initialisation (`_Wiring.pull_inputs`, `_Wiring.publish`, the algorithm's plan).

Failures: a component's call that fails raises `StepFailedError` naming it. In initialisation the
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
from harness.master.algorithms import Algorithm, GaussSeidel
from harness.master.connections import CheckedConnections, check_against_slaves
from harness.master.protocols import NUMERIC, Connection, Manipulator, Observer, Slave, ValueBlock


def _nothing() -> None:
    """The publish of a component without published outputs."""


class _Wiring:
    """Per-component buffers and the ready-made per-step operations on them.

    `gathers`: (take, indices, out) with take = the bound `take` of a joint buffer: one call fills
    one input block from the published outputs; `forced`: (array, index, value) of the overrides;
    `writes`: the write of every input block, then of every extra (override-only) block. `forced`
    and `writes` are changed in place by `Execution.override` / `release`, so the closures
    `pull_inputs` and `publish` made once stay right."""

    __slots__ = (
        "slave",
        "decimation",
        "in_blocks",
        "out_blocks",
        "probe_blocks",
        "feeds",
        "gathers",
        "overrides",
        "forced",
        "writes",
        "publish",
        "pull_inputs",
        "write_inputs",
        "extra_blocks",
        "in_index",
        "out_index",
        "probe_index",
    )

    def __init__(self, slave: Slave, decimation: int) -> None:
        self.slave = slave
        self.decimation = decimation
        self.in_blocks: dict[str, ValueBlock] = {}
        self.out_blocks: dict[str, ValueBlock] = {}
        self.probe_blocks: dict[str, ValueBlock] = {}
        self.extra_blocks: dict[str, ValueBlock] = {}
        self.in_index: dict[str, tuple[str, int]] = {}
        self.out_index: dict[str, tuple[str, int]] = {}
        self.probe_index: dict[str, tuple[str, int]] = {}
        #: per input type: the connection feeding each input of the block, in block order
        self.feeds: dict[str, list[Connection]] = {}
        self.gathers: list[tuple[object, np.ndarray, np.ndarray]] = []
        self.overrides: dict[str, tuple[np.ndarray, int, float]] = {}
        self.forced: list[tuple[np.ndarray, int, float]] = []
        self.writes: list[object] = []
        self.publish = _nothing
        forced, writes = self.forced, self.writes

        def write_inputs() -> None:
            for arr, idx, value in forced:
                arr[idx] = value
            for write in writes:
                write()

        gathers = self.gathers

        def pull_inputs() -> None:
            for take, idx, out in gathers:
                take(idx, None, out, "wrap")
            for arr, idx, value in forced:
                arr[idx] = value
            for write in writes:
                write()

        self.write_inputs = write_inputs
        self.pull_inputs = pull_inputs

    def refresh_writes(self) -> None:
        """Re-list the overrides and the block writes after an override changed."""
        self.forced[:] = self.overrides.values()
        self.writes[:] = [b.write for b in (*self.in_blocks.values(), *self.extra_blocks.values())]


class Execution:
    """Components + connections + a fixed base step; see the module docstring for the call order.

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
        names = [s.name for s in slaves]
        if len(set(names)) != len(names):
            raise HarnessError("duplicate component names", element="Elements")
        self.slaves = list(slaves)
        self.by_name = {s.name: s for s in slaves}
        if not isinstance(connections, CheckedConnections):
            connections = check_against_slaves(slaves, connections)
        self.connections = list(connections)
        self.step_size = float(step)
        self.start_time = float(start)
        self.algorithm = algorithm or GaussSeidel()
        decimation = dict(decimation or {})
        for name, n in decimation.items():
            if name not in self.by_name or int(n) != n or n < 1:
                raise HarnessError(f"bad decimation {n!r} for component {name!r}", element="decimation")
        self.wiring = {s.name: _Wiring(s, int(decimation.get(s.name, 1))) for s in slaves}
        self.max_init_passes = max_init_passes
        self.observers: list[Observer] = []
        self.manipulators: list[Manipulator] = []
        self.k = 0
        self._watch: dict[str, list[str]] = {s.name: [] for s in slaves}
        self._probe_reads: list[object] = []
        self._joint: dict[str, np.ndarray] = {}
        self._joint_start: dict[tuple[str, str], int] = {}
        self._built = False

    # ---------------------------------------------------------------- configuration
    def add_observer(self, observer: Observer) -> None:
        self.observers.append(observer)

    def add_manipulator(self, manipulator: Manipulator) -> None:
        self.manipulators.append(manipulator)

    def time(self, k: int) -> float:
        """t_k = t0 + k*h."""
        return self.start_time + k * self.step_size

    def watch(self, component: str, variable: str) -> None:
        """Register a numeric variable to observe; call in `attach`, read with `watched_arrays`.

        Outputs are the published values; any other variable is read from the component when
        `refresh_probes()` is called (the recorder does this before it samples).
        """
        where = f"{component}.{variable}"
        if self._built:
            raise HarnessError("watch() must be called before initialization", element=where)
        slave = self.by_name.get(component)
        if slave is None:
            raise HarnessError(f"unknown component {component!r}", element=where)
        info = slave.variables.get(variable)
        if info is None:
            raise HarnessError(f"component {component} has no variable {variable!r}", element=where)
        if info.type not in NUMERIC:
            raise HarnessError(f"{where}: type {info.type} cannot be observed", element=where)
        if variable not in self._watch[component]:
            self._watch[component].append(variable)

    def watched_arrays(self, component: str, variable: str) -> tuple[np.ndarray, int]:
        """(array, index) of a watched variable after initialization (fast access for observers)."""
        w = self.wiring[component]
        if variable in w.out_index:
            kind, idx = w.out_index[variable]
            return w.out_blocks[kind].values, idx
        kind, idx = w.probe_index[variable]
        return w.probe_blocks[kind].values, idx

    def refresh_probes(self) -> None:
        """Read the watched non-output variables from the components (read-only FMI get calls)."""
        for read in self._probe_reads:
            read()

    def override(self, component: str, variable: str, value: float) -> None:
        """Force an input to `value` from now on (wins over a connection) until `release`."""
        w = self.wiring.get(component)
        info = w.slave.variables.get(variable) if w else None
        if info is None or info.causality not in ("input", "parameter") or info.type not in NUMERIC:
            raise HarnessError(
                f"cannot override {component}.{variable}: not a numeric input",
                element=f"{component}.{variable}",
            )
        if variable in w.in_index:
            kind, idx = w.in_index[variable]
            w.overrides[variable] = (w.in_blocks[kind].values, idx, value)
        else:
            key = f"{info.type}:{variable}"
            if key not in w.extra_blocks:
                w.extra_blocks[key] = w.slave.block(info.type, [variable])
            w.overrides[variable] = (w.extra_blocks[key].values, 0, value)
        w.refresh_writes()

    def release(self, component: str, variable: str) -> None:
        """End an override; a connected input takes the connection's value again at the next pull."""
        w = self.wiring[component]
        w.overrides.pop(variable, None)
        key = next((k for k in w.extra_blocks if k.endswith(f":{variable}")), None)
        if key is not None:
            del w.extra_blocks[key]
        w.refresh_writes()

    # ---------------------------------------------------------------- buffers
    def _build(self) -> None:
        """The blocks, the joint buffers of the published outputs and the per-step operations.

        Every published output of one type lives in one joint array (components in declaration
        order, each its outputs in block order): each component's output block reads straight into
        its slice, and one `take` per input block and step gathers a component's connected inputs."""
        connected_in: dict[str, list[str]] = {s.name: [] for s in self.slaves}
        connected_out: dict[str, list[str]] = {s.name: [] for s in self.slaves}
        feed: dict[tuple[str, str], Connection] = {}
        for c in self.connections:
            connected_in[c.dst].append(c.dst_var)
            feed[(c.dst, c.dst_var)] = c
            if c.src_var not in connected_out[c.src]:
                connected_out[c.src].append(c.src_var)
        outs: dict[str, list[str]] = {}
        for s in self.slaves:
            watched = (v for v in self._watch[s.name] if s.variables[v].causality == "output")
            outs[s.name] = list(dict.fromkeys([*connected_out[s.name], *watched]))
        for kind in NUMERIC:
            offset = 0
            for s in self.slaves:
                self._joint_start[(s.name, kind)] = offset
                offset += sum(1 for v in outs[s.name] if s.variables[v].type == kind)
            self._joint[kind] = np.zeros(offset, dtype=np.float64 if kind == "Real" else np.intc)
        for s in self.slaves:
            w = self.wiring[s.name]
            probes = [v for v in self._watch[s.name] if s.variables[v].causality != "output"]
            w.out_blocks, w.out_index, copies = self._output_blocks(s, outs[s.name])
            w.publish = _publisher([b.read for b in w.out_blocks.values()], copies)
            w.probe_blocks, w.probe_index = self._blocks(s, probes)
            # order inputs by source (as before the joint buffers: the FMUs see the same call)
            ins = sorted(connected_in[s.name], key=lambda v: self._source_key(s.name, v))
            w.in_blocks, w.in_index = self._blocks(s, ins)
        for s in self.slaves:
            w = self.wiring[s.name]
            w.feeds = {kind: [] for kind in w.in_blocks}
            for var, (kind, _i) in w.in_index.items():
                w.feeds[kind].append(feed[(s.name, var)])
            w.gathers[:] = [
                (
                    self._joint[kind].take,
                    np.array([self.joint_index(c.src, c.src_var) for c in conns], dtype=np.intp),
                    w.in_blocks[kind].values,
                )
                for kind, conns in w.feeds.items()
            ]
            w.refresh_writes()
        self._probe_reads = [b.read for w in self.wiring.values() for b in w.probe_blocks.values()]
        self._built = True

    def _output_blocks(
        self, slave: Slave, names: Sequence[str]
    ) -> tuple[dict[str, ValueBlock], dict[str, tuple[str, int]], list[tuple[np.ndarray, np.ndarray]]]:
        """The output blocks of `slave` over their slices of the joint buffers; (slice, own values)
        for a block that has its own buffer (a `Slave` whose `block` takes no `values`)."""
        blocks: dict[str, ValueBlock] = {}
        index: dict[str, tuple[str, int]] = {}
        copies = []
        for kind in NUMERIC:
            sel = [n for n in names if slave.variables[n].type == kind]
            if not sel:
                continue
            start = self._joint_start[(slave.name, kind)]
            view = self._joint[kind][start : start + len(sel)]
            try:
                block = slave.block(kind, sel, view)
            except TypeError:  # a Slave of the protocol without `values`: its block is copied
                block = slave.block(kind, sel)
            if block.values is not view:
                copies.append((view, block.values))
            blocks[kind] = block
            index.update({n: (kind, i) for i, n in enumerate(sel)})
        return blocks, index, copies

    def joint(self, kind: str = "Real") -> np.ndarray:
        """Every published output of type `kind` in one array (after initialization); read-only
        for observers. Positions: `joint_index`."""
        return self._joint[kind]

    def joint_slice(self, component: str, kind: str = "Real") -> slice:
        """Where the published outputs of type `kind` of `component` lie in `joint(kind)`."""
        start = self._joint_start[(component, kind)]
        block = self.wiring[component].out_blocks.get(kind)
        return slice(start, start + (0 if block is None else len(block.values)))

    def joint_index(self, component: str, variable: str) -> int:
        """Position of a published output (connected or watched) in `joint(its type)`."""
        kind, idx = self.wiring[component].out_index[variable]
        return self._joint_start[(component, kind)] + idx

    def _source_key(self, dst: str, var: str) -> tuple[int, int]:
        for c in self.connections:
            if c.dst == dst and c.dst_var == var:
                return ([s.name for s in self.slaves].index(c.src), self.connections.index(c))
        return (len(self.slaves), 0)  # pragma: no cover

    @staticmethod
    def _blocks(
        slave: Slave, names: Sequence[str]
    ) -> tuple[dict[str, ValueBlock], dict[str, tuple[str, int]]]:
        blocks: dict[str, ValueBlock] = {}
        index: dict[str, tuple[str, int]] = {}
        for kind in NUMERIC:
            sel = [n for n in names if slave.variables[n].type == kind]
            if sel:
                blocks[kind] = slave.block(kind, sel)
                index.update({n: (kind, i) for i, n in enumerate(sel)})
        return blocks, index

    def pull(self, name: str) -> None:
        """Set the connected inputs of `name` from the published outputs, then the overrides, then
        write every input block to the component."""
        self.wiring[name].pull_inputs()

    def publish(self, name: str) -> None:
        """Read the outputs of `name` into its published buffers."""
        self.wiring[name].publish()

    def published(self, component: str, variable: str) -> float:
        """The current published value of an output that is connected or watched."""
        w = self.wiring[component]
        kind, idx = w.out_index[variable]
        return w.out_blocks[kind].values[idx]

    # ---------------------------------------------------------------- life cycle
    def initialize(self, stop_time: float | None = None) -> None:
        """Attach observers and manipulators, set up, and initialize with propagation to a fixed point."""
        for o in self.observers:
            o.attach(self)
        for m in self.manipulators:
            m.attach(self)
        self._build()
        self.algorithm.setup(self)
        for s in self.slaves:
            s.setup_experiment(self.start_time, stop_time)
        for s in self.slaves:
            s.enter_initialization_mode()
        for m in self.manipulators:
            m.step_commencing(0, self.start_time)
        for s in self.slaves:
            self.publish(s.name)
        order = self.algorithm.order
        for _ in range(self.max_init_passes):
            changed: list[str] = []
            for name in order:
                before = [b.values.copy() for b in self.wiring[name].out_blocks.values()]
                self.pull(name)
                self.publish(name)
                for old, (kind, block) in zip(before, self.wiring[name].out_blocks.items(), strict=True):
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
            self.publish(s.name)
        self.k = 0
        for o in self.observers:
            o.sample(0, self.start_time)

    def nonfinite_culprit(self) -> tuple[str, list[str]] | None:
        """(component, its non-finite Real outputs) of the first component in the algorithm's order
        whose published outputs are not finite while its connected inputs are; else of the first with
        non-finite outputs; None when every published output is finite."""
        found = []
        for name in self.algorithm.order or [s.name for s in self.slaves]:
            w = self.wiring[name]
            out = w.out_blocks.get("Real")
            if out is None or np.isfinite(out.values).all():
                continue
            bad = [
                v for v, (kind, i) in w.out_index.items() if kind == "Real" and not np.isfinite(out.values[i])
            ]
            inputs = w.in_blocks.get("Real")
            if inputs is None or np.isfinite(inputs.values).all():
                return name, bad
            found.append((name, bad))
        return found[0] if found else None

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


def _publisher(reads: Sequence[object], copies: Sequence[tuple[np.ndarray, np.ndarray]]) -> object:
    """One call that reads every output block (and copies the blocks with their own buffer)."""
    if not copies and len(reads) == 1:
        return reads[0]
    if not reads:
        return _nothing

    def publish() -> None:
        for read in reads:
            read()
        for view, values in copies:
            view[:] = values

    return publish


def n_steps_for(start: float, stop: float, step: float) -> int:
    """Number of base steps from start to stop: round when within 1e-6 steps, else ceil."""
    n = (stop - start) / step
    r = round(n)
    return int(r) if abs(n - r) < 1e-6 else math.ceil(n)
