"""The system structure (`SystemStructure.ssd`): components with their connectors, parameter
bindings and step-size hints; connections; units; the default experiment.

The subset read is the one libcosim reads: one flat `ssd:System` of FMU components, connectors
declared on each component with their type and unit, parameter bindings (the `.ssv` file named by
`source`, or an inline `ssv:ParameterSet`), `ssd:DefaultExperiment` with start and stop time and the
`com.opensimulationplatform` annotation `osp:Algorithm/osp:FixedStepAlgorithm@baseStepSize`. A
component may carry the OSP annotation `osp:StepSizeHint@value` (its own step, a multiple of the
base step: the component steps every N base steps). Anything else found is a `Problem`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lxml import etree

from harness.errors import Problem
from harness.ssp.names import FMU_MIME, NS, TYPES, local, osp_children
from harness.ssp.ssv import ParameterSet, read_parameter_set

PARAMETER_SET_MIME = "application/x-ssp-parameter-set"


@dataclass(frozen=True)
class Connector:
    """A connector declared on a component in the SSD."""

    name: str
    kind: str
    type: str | None
    unit: str | None
    line: int


@dataclass(frozen=True)
class Binding:
    """A ParameterBinding of a component: `source` (.ssv path in the archive) or an inline set."""

    source: str | None
    prefix: str
    line: int
    inline: ParameterSet | None = None


@dataclass
class ComponentDecl:
    """An FMU component of the system."""

    name: str
    source: str
    connectors: dict[str, Connector]
    bindings: list[Binding]
    step_size_hint: float | None
    line: int


@dataclass(frozen=True)
class ConnectionDecl:
    """A connection `start_element.start_connector -> end_element.end_connector`."""

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str
    line: int

    def __str__(self) -> str:
        return f"{self.start_element}.{self.start_connector} -> {self.end_element}.{self.end_connector}"


@dataclass(frozen=True)
class Experiment:
    """`ssd:DefaultExperiment`: start and stop time, the OSP base step (None where not given)."""

    start_time: float | None = None
    stop_time: float | None = None
    step_size: float | None = None


def _float(text: str | None) -> float | None:
    return None if text is None else float(text)


def _type_of(el: etree._Element) -> tuple[str | None, str | None]:
    for child in el:
        if isinstance(child.tag, str) and child.tag.startswith(f"{{{NS['ssc']}}}") and local(child) in TYPES:
            return local(child), child.get("unit")
    return None, None


def read_components(system: etree._Element, label: str, problems: list[Problem]) -> dict[str, ComponentDecl]:
    """The FMU components of `ssd:Elements`, by name; other elements are problems."""
    components: dict[str, ComponentDecl] = {}
    elements = system.find("ssd:Elements", NS)
    for el in elements if elements is not None else ():
        kind = local(el)
        if kind != "Component":
            if kind:
                where = f"{kind} {el.get('name', '?')} (line {el.sourceline})"
                problems.append(Problem(label, where, "only flat systems of FMU components are supported"))
            continue
        comp = read_component(el, label, problems, components)
        components[comp.name] = comp
    return components


def read_component(
    el: etree._Element, label: str, problems: list[Problem], known: dict[str, ComponentDecl]
) -> ComponentDecl:
    """One `ssd:Component` (`known`: the components read before it, for the duplicate check)."""
    name = el.get("name", "")
    where = f"Component {el.get('name', '?')} (line {el.sourceline})"
    if el.get("type", FMU_MIME) != FMU_MIME:
        problems.append(Problem(label, where, f"component type {el.get('type')!r} is not an FMU"))
    if name in known:
        problems.append(Problem(label, where, "duplicate component name"))
    connectors = read_connectors(el, name, label, problems)
    bindings = [read_binding(b, name, label, problems)
                for b in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS)]
    hint = read_step_size_hint(el, where, label, problems)
    return ComponentDecl(name, el.get("source", ""), connectors, bindings, hint, el.sourceline or 0)


def read_connectors(
    el: etree._Element, component: str, label: str, problems: list[Problem]
) -> dict[str, Connector]:
    """The `ssd:Connectors` of a component, by name (a duplicate is a problem; the last one is kept)."""
    connectors: dict[str, Connector] = {}
    for c in el.findall("ssd:Connectors/ssd:Connector", NS):
        ctype, unit = _type_of(c)
        cname = c.get("name", "")
        if cname in connectors:
            where = f"Connector {component}.{cname} (line {c.sourceline})"
            problems.append(Problem(label, where, "duplicate connector"))
        connectors[cname] = Connector(cname, c.get("kind", ""), ctype, unit, c.sourceline or 0)
    return connectors


def read_binding(b: etree._Element, component: str, label: str, problems: list[Problem]) -> Binding:
    """One `ssd:ParameterBinding`: its source or inline set; mappings and other types are problems."""
    line = b.sourceline or 0
    where = f"ParameterBinding of {component} (line {line})"
    inline = None
    values = b.find("ssd:ParameterValues", NS)
    if values is not None:
        pset_el = values.find("ssv:ParameterSet", NS)
        if pset_el is not None:
            inline = read_parameter_set(pset_el, label, problems)
    if b.get("type", PARAMETER_SET_MIME) != PARAMETER_SET_MIME:
        problems.append(Problem(label, where, f"binding type {b.get('type')!r} unsupported"))
    if b.find("ssd:ParameterMapping", NS) is not None:
        problems.append(Problem(label, where, "parameter mappings are not supported"))
    if b.get("sourceBase", "SSD") != "SSD":
        problems.append(Problem(label, where, "only sourceBase='SSD' is supported"))
    return Binding(b.get("source"), b.get("prefix", ""), line, inline)


def read_step_size_hint(el: etree._Element, where: str, label: str, problems: list[Problem]) -> float | None:
    """The component's `osp:StepSizeHint@value` (s), None if absent or not a positive finite number."""
    hint = None
    for child in osp_children(el.find("ssd:Annotations", NS)):
        if local(child) == "StepSizeHint":
            try:
                hint = float(child.get("value", ""))
            except ValueError:
                hint = math.nan
            if not (math.isfinite(hint) and hint > 0):
                problems.append(
                    Problem(label, where, "osp:StepSizeHint value is not a positive finite number")
                )
                hint = None
    return hint


def read_connections(system: etree._Element, label: str, problems: list[Problem]) -> list[ConnectionDecl]:
    """The `ssd:Connections` between components (system connectors and transformations are problems)."""
    if system.find("ssd:Connectors", NS) is not None:
        problems.append(Problem(label, f"System {system.get('name')}", "system connectors are not supported"))
    connections: list[ConnectionDecl] = []
    for c in system.findall("ssd:Connections/ssd:Connection", NS):
        line = c.sourceline or 0
        start, end = c.get("startElement"), c.get("endElement")
        conn = ConnectionDecl(
            start or "", c.get("startConnector", ""), end or "", c.get("endConnector", ""), line
        )
        where = f"Connection {conn} (line {line})"
        if not start or not end:
            why = "connections to system connectors are not supported (flat systems only)"
            problems.append(Problem(label, where, why))
            continue
        if any(local(t) != "ConnectionGeometry" and local(t) != "Annotations" for t in c):
            problems.append(Problem(label, where, "connection transformations are not supported"))
        connections.append(conn)
    return connections


def read_units(doc: etree._Element) -> dict[str, dict[str, float]]:
    """`ssd:Units`: unit name -> its `ssc:BaseUnit` exponents and factor."""
    units: dict[str, dict[str, float]] = {}
    for u in doc.findall("ssd:Units/ssc:Unit", NS):
        base = u.find("ssc:BaseUnit", NS)
        units[u.get("name", "")] = {k: float(v) for k, v in (base.attrib if base is not None else {}).items()}
    return units


def read_experiment(doc: etree._Element, label: str, problems: list[Problem]) -> Experiment:
    """`ssd:DefaultExperiment` with the OSP `FixedStepAlgorithm@baseStepSize`."""
    exp = doc.find("ssd:DefaultExperiment", NS)
    if exp is None:
        return Experiment()
    step = None
    for child in osp_children(exp.find("ssd:Annotations", NS)):
        if local(child) == "FixedStepAlgorithm":
            try:
                step = float(child.get("baseStepSize", ""))
            except ValueError:
                where = f"osp:FixedStepAlgorithm (line {child.sourceline})"
                problems.append(Problem(label, where, "baseStepSize is not a number"))
    return Experiment(_float(exp.get("startTime")), _float(exp.get("stopTime")), step)
