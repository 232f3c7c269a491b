"""The co-simulation master: components, value transfer, Gauss-Seidel and Jacobi, multi-rate.

Split after libcosim: an `Execution` owns the components, the connections and the time; an
`Algorithm` steps the components and transfers values; `Observer`s only read (recorder, progress
bar); `Manipulator`s change inputs (scenario events). The master never touches ctypes or FMI: a
component is anything implementing `Slave` (`harness.fmu.FmuSlave` over fmpy, or a test mock).

Time: communication point k is at t_k = t0 + k*h (integer counter, never a running sum). Base step
k advances from t_k to t_{k+1}. A component with decimation N steps at base steps k with
k % N == 0, from t_k over N*h; its outputs are published (made visible to the others and to the
observers) at the end of its step, i.e. during base step k with (k + 1) % N == 0.

Call order:

* `Execution.initialize()`: observers' and manipulators' `attach(execution)` (they register the
  variables they watch or override) -> buffers built -> every component `setup_experiment` ->
  `enter_initialization_mode` -> manipulators' `step_commencing(0, t0)` -> all outputs published ->
  repeated passes, in the algorithm's order, of (set inputs from the connections, publish outputs)
  until a pass changes no output -> `exit_initialization_mode` -> all outputs published ->
  observers' `sample(0, t0)`.
* base step k (k = 0, 1, ...): manipulators' `step_commencing(k, t_k)` (k >= 1; k = 0 ran in
  initialization) -> `algorithm.step(k)` -> observers' `sample(k + 1, t_{k+1})`.
* `Execution.terminate()`: observers' `finish()` -> every component `terminate` and `free`.

Failures: a component's call that fails raises `StepFailedError` naming it. In initialisation the
component named is the first (in the algorithm's order) whose published Real outputs are not
finite although its connected inputs are, if there is one: a component that leaves NaN outputs
is the culprit, not the one downstream that then fails on them. Between base steps the master
checks for a signal (`harness.signals`) and stops there.

Inside `algorithm.step(k)`, "pull" means: copy the published source outputs into the component's
connected inputs, then apply the manipulators' overrides (an override wins over a connection), then
write them to the component; "publish" means: read the component's outputs into its buffers.

* Jacobi: for every due component in declaration order: pull, do_step; then publish every
  component whose step ends at t_{k+1}. Every component steps on the values of t_k.
* Gauss-Seidel: for each component in the Gauss-Seidel order: if due, pull and do_step; if its
  step ends at t_{k+1}, publish. A component later in the order sees the t_{k+1} outputs of the
  earlier ones. The order is a topological order of the graph of direct dependencies: an edge
  A -> B when an output of A feeds an input u of B and an output of B depends directly on u
  (ModelStructure/Outputs `dependencies`; "" = none; attribute missing = all inputs). Ties are
  broken by declaration order. So every input that reaches an output within the same instant is
  set from values at t_{k+1} before its component steps, and all outputs published at t_{k+1} are
  consistent; inputs without feed-through may see t_k values (they do not affect the outputs at
  t_{k+1}). A cycle among variables (output -> input -> dependent output ...) is an algebraic
  loop and is refused with the variables in it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from harness import signals
from harness.errors import HarnessError, StepFailedError

NUMERIC = ("Real", "Integer", "Boolean")
_DTYPES = {"Real": np.float64, "Integer": np.int32, "Boolean": np.int32}


@dataclass(frozen=True)
class VarInfo:
    """A component variable. `depends_on` (outputs): inputs it depends on directly; None = all."""

    name: str
    vr: int
    type: str
    causality: str
    unit: str | None = None
    start: float | int | bool | str | None = None
    variability: str | None = None
    depends_on: tuple[str, ...] | None = ()


class ValueBlock(Protocol):
    """A fixed set of variables of one type of one component, with a preallocated value array."""

    values: np.ndarray

    def read(self) -> None:
        """Component -> `values`."""

    def write(self) -> None:
        """`values` -> component."""


class Slave(Protocol):
    """What the master needs from a component (an FMU instance or a mock)."""

    name: str
    variables: Mapping[str, VarInfo]

    def block(self, type: str, names: Sequence[str]) -> ValueBlock: ...

    def set_value(self, name: str, value: float | int | bool | str) -> None: ...

    def setup_experiment(self, start: float, stop: float | None) -> None: ...

    def enter_initialization_mode(self) -> None: ...

    def exit_initialization_mode(self) -> None: ...

    def do_step(self, t: float, h: float) -> None:
        """Advance from t over h; raise `StepFailedError` on any non-OK status."""

    def terminate(self) -> None: ...

    def free(self) -> None: ...


@dataclass(frozen=True)
class Connection:
    """`src.src_var` (an output) feeds `dst.dst_var` (an input)."""

    src: str
    src_var: str
    dst: str
    dst_var: str

    def __str__(self) -> str:
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}"


class Observer(Protocol):
    """Read-only: may call `Execution.watch` in `attach`, never sets values."""

    def attach(self, execution: Execution) -> None: ...

    def sample(self, k: int, t: float) -> None:
        """Called at every communication point k (t = t0 + k*h) once its outputs are published."""

    def finish(self) -> None: ...


class Manipulator(Protocol):
    """Scenario events: may call `Execution.override` / `release`."""

    def attach(self, execution: Execution) -> None: ...

    def step_commencing(self, k: int, t: float) -> None:
        """Called before the inputs of communication point k are set."""


# ------------------------------------------------------------------------------------ dependencies
def _direct_inputs(var: VarInfo, inputs: Sequence[str]) -> tuple[str, ...]:
    if var.depends_on is None:
        return tuple(inputs)
    return tuple(d for d in var.depends_on if d in inputs)


def find_algebraic_loops(slaves: Sequence[Slave], connections: Sequence[Connection]) -> list[list[str]]:
    """Cycles of direct dependencies, each as the list of `component.variable` nodes on it."""
    graph: dict[str, list[str]] = {}
    for s in slaves:
        inputs = [v.name for v in s.variables.values() if v.causality == "input"]
        for v in s.variables.values():
            if v.causality == "output":
                for u in _direct_inputs(v, inputs):
                    graph.setdefault(f"{s.name}.{u}", []).append(f"{s.name}.{v.name}")
    for c in connections:
        graph.setdefault(f"{c.src}.{c.src_var}", []).append(f"{c.dst}.{c.dst_var}")
    loops = []
    for scc in _strongly_connected(graph):
        if len(scc) > 1:
            loops.append(_cycle_in(graph, scc))
    return loops


def _strongly_connected(graph: Mapping[str, Sequence[str]]) -> list[list[str]]:
    """Tarjan's algorithm, iterative; SCCs in a deterministic order."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    result: list[list[str]] = []
    counter = 0
    nodes = list(dict.fromkeys([*graph, *(w for ws in graph.values() for w in ws)]))
    for root in nodes:
        if root in index:
            continue
        work = [(root, 0)]
        while work:
            node, i = work.pop()
            if i == 0:
                index[node] = low[node] = counter
                counter += 1
                stack.append(node)
                on_stack.add(node)
            succ = graph.get(node, ())
            if i < len(succ):
                work.append((node, i + 1))
                w = succ[i]
                if w not in index:
                    work.append((w, 0))
                elif w in on_stack:
                    low[node] = min(low[node], index[w])
                continue
            if low[node] == index[node]:
                scc = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    scc.append(w)
                    if w == node:
                        break
                result.append(scc[::-1])
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
    return result


def _cycle_in(graph: Mapping[str, Sequence[str]], scc: Sequence[str]) -> list[str]:
    members = set(scc)
    start = min(scc)
    path, seen = [start], {start}
    node = start
    while True:
        nxt = sorted(w for w in graph.get(node, ()) if w in members)
        if start in nxt and len(path) > 1:
            return path
        step = next((w for w in nxt if w not in seen), None)
        if step is None:  # pragma: no cover - an SCC always closes
            return path
        path.append(step)
        seen.add(step)
        node = step


def describe_loop(loop: Sequence[str]) -> str:
    """`a.y -> b.u -> b.y -> a.u -> a.y` plus the components involved."""
    comps = sorted({n.split(".", 1)[0] for n in loop})
    return f"algebraic loop among {', '.join(comps)}: {' -> '.join([*loop, loop[0]])}"


def gauss_seidel_order(slaves: Sequence[Slave], connections: Sequence[Connection]) -> list[str]:
    """Topological order of the direct-dependency graph of components (ties: declaration order).

    Raises HarnessError on an algebraic loop. Components on a cycle of the component graph that is
    not an algebraic loop (possible when different outputs feed through different inputs) keep their
    declaration order among themselves.
    """
    loops = find_algebraic_loops(slaves, connections)
    if loops:
        raise HarnessError(describe_loop(loops[0]), element="Connections")
    by_name = {s.name: s for s in slaves}
    decl = {s.name: i for i, s in enumerate(slaves)}
    edges: dict[str, set[str]] = {s.name: set() for s in slaves}
    for c in connections:
        dst = by_name[c.dst]
        inputs = [v.name for v in dst.variables.values() if v.causality == "input"]
        if c.src != c.dst and any(
            c.dst_var in _direct_inputs(v, inputs) for v in dst.variables.values() if v.causality == "output"
        ):
            edges[c.src].add(c.dst)
    # condense cycles of the component graph, then Kahn with declaration priority
    sccs = _strongly_connected({k: sorted(v) for k, v in edges.items()})
    group = {n: min(scc, key=decl.__getitem__) for scc in sccs for n in scc}
    members: dict[str, list[str]] = {}
    for n in sorted(decl, key=decl.__getitem__):
        members.setdefault(group[n], []).append(n)
    g_edges = {g: {group[d] for n in ms for d in edges[n]} - {g} for g, ms in members.items()}
    indeg = {g: 0 for g in members}
    for targets in g_edges.values():
        for t in targets:
            indeg[t] += 1
    order: list[str] = []
    ready = sorted((g for g, d in indeg.items() if d == 0), key=decl.__getitem__)
    while ready:
        g = ready.pop(0)
        order.extend(members[g])
        for t in g_edges[g]:
            indeg[t] -= 1
            if indeg[t] == 0:
                ready.append(t)
        ready.sort(key=decl.__getitem__)
    return order


# ------------------------------------------------------------------------------------ execution
class _Wiring:
    """Per-component buffers: connected inputs, published outputs, links from the sources."""

    __slots__ = (
        "slave",
        "decimation",
        "in_blocks",
        "out_blocks",
        "probe_blocks",
        "links",
        "overrides",
        "extra_blocks",
        "in_index",
        "out_index",
        "probe_index",
        "_pull_ops",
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
        self.links: list[tuple[np.ndarray, object, np.ndarray, object]] = []
        self.overrides: dict[str, tuple[np.ndarray, int, float]] = {}


class Execution:
    """Components + connections + a fixed base step; see the module docstring for the call order."""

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
        self._built = False
        self._check_connections()

    # ---------------------------------------------------------------- configuration
    def _check_connections(self) -> None:
        fed: dict[tuple[str, str], Connection] = {}
        for c in self.connections:
            for comp, var, causality in ((c.src, c.src_var, "output"), (c.dst, c.dst_var, "input")):
                slave = self.by_name.get(comp)
                if slave is None:
                    raise HarnessError(f"connection {c}: unknown component {comp!r}", element="Connections")
                info = slave.variables.get(var)
                if info is None or info.causality != causality:
                    raise HarnessError(
                        f"connection {c}: {comp}.{var} is not an {causality}", element="Connections"
                    )
                if info.type not in NUMERIC:
                    raise HarnessError(f"connection {c}: type {info.type} unsupported", element="Connections")
            if self.by_name[c.src].variables[c.src_var].type != self.by_name[c.dst].variables[c.dst_var].type:
                raise HarnessError(f"connection {c}: type mismatch", element="Connections")
            if (c.dst, c.dst_var) in fed:
                raise HarnessError(
                    f"input {c.dst}.{c.dst_var} fed twice ({fed[c.dst, c.dst_var]} and {c})",
                    element="Connections",
                )
            fed[c.dst, c.dst_var] = c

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
        for w in self.wiring.values():
            for block in w.probe_blocks.values():
                block.read()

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

    def release(self, component: str, variable: str) -> None:
        """End an override; a connected input takes the connection's value again at the next pull."""
        w = self.wiring[component]
        w.overrides.pop(variable, None)
        key = next((k for k in w.extra_blocks if k.endswith(f":{variable}")), None)
        if key is not None:
            del w.extra_blocks[key]

    # ---------------------------------------------------------------- buffers
    def _build(self) -> None:
        connected_in: dict[str, list[str]] = {s.name: [] for s in self.slaves}
        connected_out: dict[str, list[str]] = {s.name: [] for s in self.slaves}
        for c in self.connections:
            connected_in[c.dst].append(c.dst_var)
            if c.src_var not in connected_out[c.src]:
                connected_out[c.src].append(c.src_var)
        for s in self.slaves:
            w = self.wiring[s.name]
            outs = list(
                dict.fromkeys(
                    [
                        *connected_out[s.name],
                        *(v for v in self._watch[s.name] if s.variables[v].causality == "output"),
                    ]
                )
            )
            probes = [v for v in self._watch[s.name] if s.variables[v].causality != "output"]
            w.out_blocks, w.out_index = self._blocks(s, outs)
            w.probe_blocks, w.probe_index = self._blocks(s, probes)
            # order inputs by source so each link writes a contiguous slice
            ins = sorted(connected_in[s.name], key=lambda v: self._source_key(s.name, v))
            w.in_blocks, w.in_index = self._blocks(s, ins)
        for s in self.slaves:
            w = self.wiring[s.name]
            by_src: dict[tuple[str, str], list[Connection]] = {}
            for c in self.connections:
                if c.dst == s.name:
                    by_src.setdefault((c.src, s.variables[c.dst_var].type), []).append(c)
            for (src, kind), conns in by_src.items():
                sw = self.wiring[src]
                src_idx = np.array([sw.out_index[c.src_var][1] for c in conns], dtype=np.intp)
                dst_idx = np.array([w.in_index[c.dst_var][1] for c in conns], dtype=np.intp)
                w.links.append(
                    (
                        w.in_blocks[kind].values,
                        _as_slice(dst_idx),
                        sw.out_blocks[kind].values,
                        _as_slice(src_idx),
                    )
                )
        self._built = True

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
        """Set the connected inputs of `name` from the published outputs, then the overrides."""
        w = self.wiring[name]
        for dst, d_idx, src, s_idx in w.links:
            dst[d_idx] = src[s_idx]
        for arr, idx, value in w.overrides.values():
            arr[idx] = value
        for block in w.in_blocks.values():
            block.write()
        for block in w.extra_blocks.values():
            block.write()

    def publish(self, name: str) -> None:
        """Read the outputs of `name` into its published buffers."""
        for block in self.wiring[name].out_blocks.values():
            block.read()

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
        """`n_steps` base steps; a signal received meanwhile stops the run between two steps."""
        step = self.step
        pending = signals.pending
        signals.raise_pending()
        for _ in range(n_steps):
            step()
            if pending():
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


def _as_slice(idx: np.ndarray) -> object:
    """A slice when the indices are contiguous and increasing (cheaper copy), else the index array."""
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


def n_steps_for(start: float, stop: float, step: float) -> int:
    """Number of base steps from start to stop: round when within 1e-6 steps, else ceil."""
    n = (stop - start) / step
    r = round(n)
    return int(r) if abs(n - r) < 1e-6 else math.ceil(n)


# ------------------------------------------------------------------------------------ algorithms
class Algorithm:
    """Base: `setup(execution)` computes `order`; `step(k)` advances every due component."""

    name = "algorithm"

    def __init__(self) -> None:
        self.order: list[str] = []
        self.execution: Execution | None = None

    def setup(self, execution: Execution) -> None:
        self.execution = execution
        self.order = [s.name for s in execution.slaves]
        self._plan(execution)

    def _plan(self, execution: Execution) -> None:
        ex = execution
        self._entries = [(name, ex.wiring[name].slave, ex.wiring[name].decimation) for name in self.order]

    def step(self, k: int) -> None:  # pragma: no cover - abstract
        raise NotImplementedError


class Jacobi(Algorithm):
    """Every due component steps on the values published at t_k; then the finished ones publish."""

    name = "jacobi"

    def step(self, k: int) -> None:
        ex = self.execution
        t = ex.start_time + k * ex.step_size
        h = ex.step_size
        pull, publish = ex.pull, ex.publish
        for name, slave, n in self._entries:
            if k % n == 0:
                pull(name)
                slave.do_step(t, n * h)
        for name, _slave, n in self._entries:
            if (k + 1) % n == 0:
                publish(name)


class GaussSeidel(Algorithm):
    """Components step in the Gauss-Seidel order, each on the newest published values."""

    name = "gauss-seidel"

    def setup(self, execution: Execution) -> None:
        self.execution = execution
        self.order = gauss_seidel_order(execution.slaves, execution.connections)
        self._plan(execution)

    def step(self, k: int) -> None:
        ex = self.execution
        t = ex.start_time + k * ex.step_size
        h = ex.step_size
        pull, publish = ex.pull, ex.publish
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


ALGORITHMS: dict[str, type[Algorithm]] = {"gauss-seidel": GaussSeidel, "jacobi": Jacobi}


# ------------------------------------------------------------------------------------ manipulators
@dataclass
class InputOverride:
    """Manipulator: set `component.variable` to `value` from `t_start` (until `t_end`, if given)."""

    component: str
    variable: str
    value: float
    t_start: float
    t_end: float | None = None

    def attach(self, execution: Execution) -> None:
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
