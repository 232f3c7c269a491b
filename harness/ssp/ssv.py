"""Parameter values (`ssv:ParameterSet`, in an .ssv file or inline in a ParameterBinding)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from harness.errors import Problem
from harness.ssp.names import NS, TYPES, local
from harness.ssp.safe_xml import parse_xml, schema_problems


@dataclass(frozen=True)
class Parameter:
    """One parameter value of a parameter set."""

    name: str
    type: str
    value: float | int | bool | str
    unit: str | None
    line: int


@dataclass
class ParameterSet:
    """An `ssv:ParameterSet` (an .ssv file or inline)."""

    name: str
    file: str
    parameters: list[Parameter] = field(default_factory=list)


def parse_value(el: etree._Element, kind: str) -> float | int | bool | str:
    """The `value` attribute of an `ssv:Real`/`Integer`/`Boolean`/`String` (ValueError if invalid)."""
    raw = el.get("value", "")
    if kind == "Real":
        return float(raw)
    if kind == "Integer":
        return int(raw)
    if kind == "Boolean":
        if raw.strip() not in ("true", "false", "1", "0"):
            raise ValueError(raw)
        return raw.strip() in ("true", "1")
    return raw


def read_parameter(p: etree._Element, label: str, problems: list[Problem]) -> Parameter | None:
    """One `ssv:Parameter`; an unsupported type or an invalid value is a problem (None)."""
    value_el = next((c for c in p if local(c) in TYPES), None)
    if value_el is None:  # excluded by the schema
        return None
    kind = local(value_el)
    name = p.get("name", "")
    where = f"Parameter {name} (line {p.sourceline})"
    if kind in ("Enumeration", "Binary"):
        problems.append(Problem(label, where, f"{kind} unsupported"))
        return None
    try:
        value = parse_value(value_el, kind)
    except ValueError:
        problems.append(Problem(label, where, f"{value_el.get('value', '')!r} is not a valid {kind} value"))
        return None
    return Parameter(name, kind, value, value_el.get("unit"), p.sourceline or 0)


def read_parameter_set(el: etree._Element, label: str, problems: list[Problem]) -> ParameterSet:
    """An `ssv:ParameterSet` element; the problems of its parameters are appended to `problems`."""
    pset = ParameterSet(el.get("name", ""), label)
    params = el.find("ssv:Parameters", NS)
    for p in params if params is not None else ():
        if local(p) != "Parameter":
            continue
        parameter = read_parameter(p, label, problems)
        if parameter is not None:
            pset.parameters.append(parameter)
    return pset


def read_ssv(path: Path, label: str, problems: list[Problem]) -> ParameterSet | None:
    """Read and validate an .ssv file; schema problems are appended and None returned."""
    tree = parse_xml(path, label)
    found = schema_problems(tree, "SystemStructureParameterValues.xsd", label)
    if found:
        problems.extend(found)
        return None
    return read_parameter_set(tree.getroot(), label, problems)
