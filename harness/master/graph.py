"""The dependency graph of a system: direct feed-through, algebraic loops, the Gauss-Seidel order.

Nodes are `component.variable`. An edge runs from each connected output to the input it feeds,
and from an input u of a component to each of its outputs that depends on u directly
(ModelStructure/Outputs `dependencies`; "" = none; attribute missing = all inputs). A cycle of
this graph is an algebraic loop and is refused with the variables on it.

The feed-through components (`feedthrough_order`) are those with an output that depends directly on a
connected input: at a communication point their outputs follow their inputs without a step, and the
algorithms re-read them there (`harness.master.algorithms`).

The Gauss-Seidel order is a topological order of the component graph with an edge A -> B when an
output of A feeds an input u of B and an output of B depends directly on u; ties are broken by
declaration order. So every input that reaches an output within the same instant is set from
values at t_{k+1} before its component steps; inputs without feed-through may see t_k values
(they do not affect the outputs at t_{k+1}).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from harness.errors import HarnessError
from harness.master.protocols import Connection, Slave, VarInfo


def _direct_inputs(var: VarInfo, inputs: Sequence[str]) -> tuple[str, ...]:
    if var.depends_on is None:
        return tuple(inputs)
    return tuple(d for d in var.depends_on if d in inputs)


def _feeds_through(c: Connection, dst: Slave) -> bool:
    """True when connection `c` ends at an input of `dst` that an output of `dst` depends on
    directly (a self-link does not count)."""
    if c.src == c.dst:
        return False
    inputs = [v.name for v in dst.variables.values() if v.causality == "input"]
    outputs = [v for v in dst.variables.values() if v.causality == "output"]
    return any(c.dst_var in _direct_inputs(v, inputs) for v in outputs)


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
    for scc in strongly_connected(graph):
        if len(scc) > 1:
            loops.append(_cycle_in(graph, scc))
    return loops


def strongly_connected(graph: Mapping[str, Sequence[str]]) -> list[list[str]]:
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
        if _feeds_through(c, by_name[c.dst]):
            edges[c.src].add(c.dst)
    # condense cycles of the component graph, then Kahn with declaration priority
    sccs = strongly_connected({k: sorted(v) for k, v in edges.items()})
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


def feedthrough_order(slaves: Sequence[Slave], connections: Sequence[Connection]) -> list[str]:
    """The components with an output that depends directly on a connected input, in the
    Gauss-Seidel order (so a chain of them is resolved from its start). Components on an algebraic
    loop are left out: they cannot be resolved without iterating (Jacobi's delay breaks the loop;
    Gauss-Seidel refuses it)."""
    by_name = {s.name: s for s in slaves}
    on_loop = {n.split(".", 1)[0] for loop in find_algebraic_loops(slaves, connections) for n in loop}
    fed = {c.dst for c in connections if _feeds_through(c, by_name[c.dst])}
    acyclic = [c for c in connections if c.src not in on_loop and c.dst not in on_loop]
    return [n for n in gauss_seidel_order(slaves, acyclic) if n in fed - on_loop]
