"""The one check of the connections, shared by the validator and the execution.

A connection is accepted when its start is an output and its end an input, both of the same
numeric type and unit, and no input is fed twice. `check_links` applies these rules to
connections whose ends a caller has resolved: `harness.validate.check_connections` resolves them
from the archive (declared connectors, the FMUs' variables) and its result, `CheckedConnections`,
is what `harness.run` gives the `Execution`; an `Execution` given plain connections (tests,
benchmarks) resolves them from its components with `check_against_slaves`, through the same rules.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TypeVar

from harness.errors import HarnessError
from harness.master.protocols import NUMERIC, Connection, Slave

C = TypeVar("C")


@dataclass(frozen=True)
class End:
    """One end of a connection as the check sees it (`name`: component.variable)."""

    name: str
    causality: str
    type: str | None
    unit: str | None


#: resolve(connection, component, variable) -> the End, a problem message, or None (already reported).
Resolver = Callable[[C, str, str], "End | str | None"]


class CheckedConnections(tuple[Connection, ...]):
    """Connections that passed `check_links`: the execution takes them without checking again."""


def end_problem(end: End, expected: str) -> str | None:
    """The causality rule: a start is an output, an end an input."""
    if end.causality != expected:
        return f"{end.name} is {end.causality}, expected an {expected}"
    return None


def link_problem(start: End, end: End) -> str | None:
    """The rules between the two ends: the same numeric type, the same unit."""
    if start.type != end.type:
        return f"type mismatch: {start.type} -> {end.type}"
    if start.type not in NUMERIC:
        return f"type {start.type} connections are not supported"
    if (start.unit or "") != (end.unit or ""):
        return f"unit mismatch: {start.unit or 'none'} -> {end.unit or 'none'}"
    return None


def check_links(
    connections: Sequence[C],
    ends: Callable[[C], tuple[tuple[str, str], tuple[str, str]]],
    resolve: Resolver,
    earlier: Callable[[C], str],
) -> tuple[list[C], list[tuple[C, str]]]:
    """(accepted connections, [(connection, problem)]) in the order given.

    `ends(c)` gives ((start component, variable), (end component, variable)); `resolve` finds
    each end; `earlier(c)` names an accepted connection in the message of an input fed twice.
    """
    good: list[C] = []
    problems: list[tuple[C, str]] = []
    fed: dict[tuple[str, str], C] = {}
    for c in connections:
        start_key, end_key = ends(c)
        found: list[End] = []
        for (component, variable), expected in ((start_key, "output"), (end_key, "input")):
            end = resolve(c, component, variable)
            why = end if isinstance(end, str) else None if end is None else end_problem(end, expected)
            if why is not None:
                problems.append((c, why))
            if isinstance(end, End) and why is None:
                found.append(end)
        if len(found) < 2:
            continue
        why = link_problem(*found)
        if why is None and end_key in fed:
            why = f"input {end_key[0]}.{end_key[1]} is fed twice (also by {earlier(fed[end_key])})"
        if why is not None:
            problems.append((c, why))
            continue
        fed[end_key] = c
        good.append(c)
    return good, problems


def check_against_slaves(slaves: Sequence[Slave], connections: Sequence[Connection]) -> CheckedConnections:
    """The connections checked against the components' variables; HarnessError on the first problem."""
    by_name: Mapping[str, Slave] = {s.name: s for s in slaves}

    def resolve(c: Connection, component: str, variable: str) -> End | str:
        slave = by_name.get(component)
        if slave is None:
            return f"unknown component {component!r}"
        info = slave.variables.get(variable)
        if info is None:
            return f"component {component} has no variable {variable!r}"
        return End(f"{component}.{variable}", info.causality, info.type, info.unit)

    good, problems = check_links(
        connections, lambda c: ((c.src, c.src_var), (c.dst, c.dst_var)), resolve, str
    )
    if problems:
        c, why = problems[0]
        raise HarnessError(f"connection {c}: {why}", element="Connections")
    return CheckedConnections(good)
