"""The value transfer: the connections, the published outputs, the inputs, the overrides, decimation.

A `Transfer` is owned by the algorithm (`Algorithm.connect`; libcosim's algorithm owns its
connections the same way) and is the one place values move between components:

* publish (`publish(name)`, `Port.publish`): read a component's outputs into its published buffers;
* pull (`pull(name)`, `Port.pull`): copy the published source outputs into the component's connected
  inputs, then apply the overrides (an override wins over a connection), then write every input
  block to the component. A coupling (`harness.master.couplings`) makes its own pulls over the same
  buffers and ends each like `Port.pull`: `Port.forced`, then `Port.writes`;
* watch (`watch`, before `build`): an observed variable; outputs are published, any other variable
  is read by `refresh_probes()`;
* override / release: force an input (or a parameter) to a value from now on.

Buffers (made by `build()`, once): every published output of one type lives in one joint array
(`joint(kind)`, components in declaration order, each its outputs in block order; positions
`joint_slice`, `joint_index`): a component's output block is a view of its slice, read by the FMU
directly, so publishing is one get call and a pull one `take` per input block. The per-step
operations are closures made once (`Port.pull`, `Port.publish`); `override` / `release` change the
lists they read (`Port.forced`, `Port.writes`) in place.

Provenance: `source_of(component, input)` is the connection feeding an input, so an error a
component raises on an input can name where the value came from (`describe_inputs`).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from harness.errors import HarnessError
from harness.master.connections import CheckedConnections, check_against_slaves
from harness.master.protocols import NUMERIC, Connection, Slave, ValueBlock


def _nothing() -> None:
    """The publish of a component without published outputs."""


class Port:
    """One component's side of the transfer: its blocks, their indices, its ready-made operations.

    `inputs` / `outputs` / `probes`: blocks by type (`outputs` are views of the joint buffers);
    `input_index` / `output_index` / `probe_index`: variable -> (type, position in its block);
    `feeds`: per input type, the connection feeding each input of the block, in block order;
    `decimation`: the component steps every `decimation` base steps; `forced`: (array, index,
    value) of the active overrides; `writes`: the write of every input block, then of every
    override-only block; `pull` / `publish`: the calls without arguments of `Transfer.pull` /
    `Transfer.publish` for this component."""

    __slots__ = (
        "slave",
        "decimation",
        "inputs",
        "outputs",
        "probes",
        "extras",
        "input_index",
        "output_index",
        "probe_index",
        "feeds",
        "gathers",
        "overrides",
        "forced",
        "writes",
        "publish",
        "pull",
    )

    def __init__(self, slave: Slave, decimation: int) -> None:
        self.slave = slave
        self.decimation = decimation
        self.inputs: dict[str, ValueBlock] = {}
        self.outputs: dict[str, ValueBlock] = {}
        self.probes: dict[str, ValueBlock] = {}
        self.extras: dict[str, ValueBlock] = {}
        self.input_index: dict[str, tuple[str, int]] = {}
        self.output_index: dict[str, tuple[str, int]] = {}
        self.probe_index: dict[str, tuple[str, int]] = {}
        self.feeds: dict[str, list[Connection]] = {}
        #: (take of a joint buffer, indices, input block values): one call fills one input block
        self.gathers: list[tuple[Callable, np.ndarray, np.ndarray]] = []
        self.overrides: dict[str, tuple[np.ndarray, int, float]] = {}
        self.forced: list[tuple[np.ndarray, int, float]] = []
        self.writes: list[Callable[[], None]] = []
        self.publish: Callable[[], None] = _nothing
        gathers, forced, writes = self.gathers, self.forced, self.writes

        def pull() -> None:
            for take, idx, out in gathers:
                take(idx, None, out, "wrap")
            for arr, idx, value in forced:
                arr[idx] = value
            for write in writes:
                write()

        self.pull = pull

    @property
    def name(self) -> str:
        return self.slave.name

    def refresh_writes(self) -> None:
        """Re-list the overrides and the block writes after an override changed."""
        self.forced[:] = self.overrides.values()
        self.writes[:] = [b.write for b in (*self.inputs.values(), *self.extras.values())]


class Transfer:
    """The value transfer of one system (see the module docstring).

    `connections` are taken as they are when they are `CheckedConnections` (the validator's result);
    plain connections are checked against the components first (`harness.master.connections`)."""

    def __init__(
        self,
        slaves: Sequence[Slave],
        connections: Sequence[Connection],
        decimation: Mapping[str, int] | None = None,
    ) -> None:
        names = [s.name for s in slaves]
        if len(set(names)) != len(names):
            raise HarnessError("duplicate component names", element="Elements")
        self.slaves = list(slaves)
        self.by_name = {s.name: s for s in slaves}
        if not isinstance(connections, CheckedConnections):
            connections = check_against_slaves(slaves, connections)
        self.connections = list(connections)
        decimation = dict(decimation or {})
        for name, n in decimation.items():
            if name not in self.by_name or int(n) != n or n < 1:
                raise HarnessError(f"bad decimation {n!r} for component {name!r}", element="decimation")
        #: component name -> its Port, in declaration order
        self.ports = {s.name: Port(s, int(decimation.get(s.name, 1))) for s in slaves}
        self._feed = {(c.dst, c.dst_var): c for c in self.connections}
        self._watch: dict[str, list[str]] = {s.name: [] for s in slaves}
        self._probe_reads: list[Callable[[], None]] = []
        self._joint: dict[str, np.ndarray] = {}
        self._joint_start: dict[tuple[str, str], int] = {}
        self.built = False

    # ---------------------------------------------------------------- configuration
    def watch(self, component: str, variable: str) -> None:
        """Register a numeric variable to observe (before `build`); read it with `watched`."""
        where = f"{component}.{variable}"
        if self.built:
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

    def source_of(self, component: str, variable: str) -> Connection | None:
        """The connection feeding input `component.variable`, or None."""
        return self._feed.get((component, variable))

    # ---------------------------------------------------------------- buffers
    def build(self) -> None:
        """The blocks, the joint buffers of the published outputs and the per-step operations."""
        connected_in: dict[str, list[str]] = {s.name: [] for s in self.slaves}
        connected_out: dict[str, list[str]] = {s.name: [] for s in self.slaves}
        for c in self.connections:
            connected_in[c.dst].append(c.dst_var)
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
        order = {s.name: i for i, s in enumerate(self.slaves)}
        position = {(c.dst, c.dst_var): i for i, c in enumerate(self.connections)}
        for s in self.slaves:
            port = self.ports[s.name]
            probes = [v for v in self._watch[s.name] if s.variables[v].causality != "output"]
            port.outputs, port.output_index, copies = self._output_blocks(s, outs[s.name])
            port.publish = _publisher([b.read for b in port.outputs.values()], copies)
            port.probes, port.probe_index = _blocks(s, probes)
            # inputs ordered by source, then connection: the FMUs see the same set calls as ever
            ins = sorted(
                connected_in[s.name],
                key=lambda v, n=s.name: (order[self._feed[(n, v)].src], position[(n, v)]),
            )
            port.inputs, port.input_index = _blocks(s, ins)
        for s in self.slaves:
            port = self.ports[s.name]
            port.feeds = {kind: [] for kind in port.inputs}
            for var, (kind, _i) in port.input_index.items():
                port.feeds[kind].append(self._feed[(s.name, var)])
            port.gathers[:] = [
                (
                    self._joint[kind].take,
                    np.array([self.joint_index(c.src, c.src_var) for c in conns], dtype=np.intp),
                    port.inputs[kind].values,
                )
                for kind, conns in port.feeds.items()
            ]
            port.refresh_writes()
        self._probe_reads = [b.read for p in self.ports.values() for b in p.probes.values()]
        self.built = True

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
        """Every published output of type `kind` in one array (after `build`). Positions: `joint_index`."""
        return self._joint[kind]

    def joint_slice(self, component: str, kind: str = "Real") -> slice:
        """Where the published outputs of type `kind` of `component` lie in `joint(kind)`."""
        start = self._joint_start[(component, kind)]
        block = self.ports[component].outputs.get(kind)
        return slice(start, start + (0 if block is None else len(block.values)))

    def joint_index(self, component: str, variable: str) -> int:
        """Position of a published output (connected or watched) in `joint(its type)`."""
        kind, idx = self.ports[component].output_index[variable]
        return self._joint_start[(component, kind)] + idx

    def output_type(self, component: str, variable: str) -> str:
        """The type of a published output (connected or watched)."""
        return self.ports[component].output_index[variable][0]

    def watched(self, component: str, variable: str) -> tuple[np.ndarray, int]:
        """(array, index) of a watched variable after `build` (the array is updated in place)."""
        port = self.ports[component]
        if variable in port.output_index:
            kind, idx = port.output_index[variable]
            return port.outputs[kind].values, idx
        kind, idx = port.probe_index[variable]
        return port.probes[kind].values, idx

    def refresh_probes(self) -> None:
        """Read the watched non-output variables from the components (read-only FMI get calls)."""
        for read in self._probe_reads:
            read()

    def published(self, component: str, variable: str) -> float:
        """The current published value of an output that is connected or watched."""
        port = self.ports[component]
        kind, idx = port.output_index[variable]
        return port.outputs[kind].values[idx]

    # ---------------------------------------------------------------- moving values
    def pull(self, name: str) -> None:
        """Set the connected inputs of `name` from the published outputs, then the overrides, then
        write every input block to the component."""
        self.ports[name].pull()

    def publish(self, name: str) -> None:
        """Read the outputs of `name` into its published buffers."""
        self.ports[name].publish()

    def override(self, component: str, variable: str, value: float) -> None:
        """Force an input to `value` from now on (wins over a connection) until `release`."""
        port = self.ports.get(component)
        info = port.slave.variables.get(variable) if port else None
        if info is None or info.causality not in ("input", "parameter") or info.type not in NUMERIC:
            raise HarnessError(
                f"cannot override {component}.{variable}: not a numeric input",
                element=f"{component}.{variable}",
            )
        if variable in port.input_index:
            kind, idx = port.input_index[variable]
            port.overrides[variable] = (port.inputs[kind].values, idx, value)
        else:
            key = f"{info.type}:{variable}"
            if key not in port.extras:
                port.extras[key] = port.slave.block(info.type, [variable])
            port.overrides[variable] = (port.extras[key].values, 0, value)
        port.refresh_writes()

    def release(self, component: str, variable: str) -> None:
        """End an override; a connected input takes the connection's value again at the next pull."""
        port = self.ports[component]
        port.overrides.pop(variable, None)
        key = next((k for k in port.extras if k.endswith(f":{variable}")), None)
        if key is not None:
            del port.extras[key]
        port.refresh_writes()

    # ---------------------------------------------------------------- diagnosis
    def nonfinite_culprit(self, order: Sequence[str]) -> tuple[str, list[str]] | None:
        """(component, its non-finite Real outputs) of the first component in `order` whose
        published outputs are not finite while its connected inputs are; else of the first with
        non-finite outputs; None when every published output is finite."""
        found = []
        for name in order or list(self.ports):
            port = self.ports[name]
            out = port.outputs.get("Real")
            if out is None or np.isfinite(out.values).all():
                continue
            bad = [
                v for v, (kind, i) in port.output_index.items()
                if kind == "Real" and not np.isfinite(out.values[i])
            ]
            inputs = port.inputs.get("Real")
            if inputs is None or np.isfinite(inputs.values).all():
                return name, bad
            found.append((name, bad))
        return found[0] if found else None

    def describe_inputs(self, component: str, mentioned_in: str | None = None) -> str:
        """Where the connected inputs of `component` came from, with their values now:
        `L = 99.9 from platform.L[1], ...`; with `mentioned_in`, only the inputs whose names occur
        in that text as words ("" when there are none)."""
        port = self.ports.get(component)
        if port is None or not port.input_index:
            return ""
        parts = []
        for var, (kind, idx) in port.input_index.items():
            if mentioned_in is not None and not _mentions(mentioned_in, var):
                continue
            c = self._feed[(component, var)]
            value = port.inputs[kind].values[idx]
            parts.append(f"{var} = {value:.6g} from {c.src}.{c.src_var}")
        return ", ".join(parts)


def _mentions(text: str, name: str) -> bool:
    """True when `name` occurs in `text` as a word of its own (`L` in `length L = 2 m`)."""
    return re.search(rf"(?<![\w\[.]){re.escape(name)}(?![\w\[])", text) is not None


def _blocks(slave: Slave, names: Sequence[str]) -> tuple[dict[str, ValueBlock], dict[str, tuple[str, int]]]:
    blocks: dict[str, ValueBlock] = {}
    index: dict[str, tuple[str, int]] = {}
    for kind in NUMERIC:
        sel = [n for n in names if slave.variables[n].type == kind]
        if sel:
            blocks[kind] = slave.block(kind, sel)
            index.update({n: (kind, i) for i, n in enumerate(sel)})
    return blocks, index


def _publisher(reads: Sequence[Callable[[], None]], copies: Sequence[tuple[np.ndarray, np.ndarray]]):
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
