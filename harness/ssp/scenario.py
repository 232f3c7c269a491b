"""A scenario: an archive folder read into its system structure and parameter sets.

`read_scenario` reads and schema-checks `SystemStructure.ssd` (`harness.ssp.ssd`), then the .ssv
files its parameter bindings name (`harness.ssp.ssv`). Malformed XML and schema violations of the
SSD raise; everything else found while reading is collected in `Scenario.problems`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from harness.errors import HarnessError, Problem, ProblemsError
from harness.ssp.archive import is_file, resolve_source
from harness.ssp.names import NS, SSD_NAME
from harness.ssp.safe_xml import parse_xml, schema_problems
from harness.ssp.ssd import (
    ComponentDecl,
    ConnectionDecl,
    read_components,
    read_connections,
    read_experiment,
    read_units,
)
from harness.ssp.ssv import Parameter, ParameterSet, read_ssv


@dataclass
class Scenario:
    """A parsed archive: system structure, parameter sets and the problems found while reading."""

    root: Path
    label: str
    name: str
    ssd_file: str
    components: dict[str, ComponentDecl]
    connections: list[ConnectionDecl]
    units: dict[str, dict[str, float]]
    start_time: float | None
    stop_time: float | None
    step_size: float | None
    parameter_sets: dict[str, ParameterSet]
    problems: list[Problem] = field(default_factory=list)

    def fmu_path(self, component: ComponentDecl) -> Path:
        return self.root / component.source

    def file_label(self, relative: str) -> str:
        return f"{self.label}/{relative}"


def read_scenario(root: Path, label: str) -> Scenario:
    """Parse and validate the archive folder `root` (`label` names it in messages)."""
    ssd_path = root / SSD_NAME
    ssd_label = f"{label}/{SSD_NAME}"
    if not ssd_path.is_file():
        raise HarnessError(f"the archive has no {SSD_NAME}", label, SSD_NAME)
    tree = parse_xml(ssd_path, ssd_label)
    found = schema_problems(tree, "SystemStructureDescription.xsd", ssd_label)
    if found:
        raise ProblemsError(found)
    problems: list[Problem] = []
    doc = tree.getroot()
    system = doc.find("ssd:System", NS)
    components = read_components(system, ssd_label, problems)
    connections = read_connections(system, ssd_label, problems)
    units = read_units(doc)
    exp = read_experiment(doc, ssd_label, problems)
    scenario = Scenario(
        root, label, doc.get("name", ""), ssd_label, components, connections, units,
        exp.start_time, exp.stop_time, exp.step_size, {}, problems,
    )
    read_bound_sets(scenario)
    return scenario


def read_bound_sets(scenario: Scenario) -> None:
    """Read each .ssv file a binding names once into `scenario.parameter_sets` (problems collected)."""
    for comp in scenario.components.values():
        for b in comp.bindings:
            if b.source is None or b.source in scenario.parameter_sets:
                continue
            where = f"ParameterBinding of {comp.name} (line {b.line})"
            path = resolve_source(scenario.root, b.source)
            if path is None:
                scenario.problems.append(
                    Problem(scenario.ssd_file, where, f"source {b.source!r} points outside the archive")
                )
                continue
            if not is_file(path):
                scenario.problems.append(Problem(scenario.ssd_file, where, f"missing file {b.source}"))
                continue
            try:
                pset = read_ssv(path, scenario.file_label(b.source), scenario.problems)
            except HarnessError as err:
                scenario.problems.append(err.problem)
                continue
            if pset is not None:
                scenario.parameter_sets[b.source] = pset


def binding_parameters(scenario: Scenario, comp: ComponentDecl) -> list[tuple[str, Parameter, str]]:
    """(target variable name, parameter, file label) for every bound value of `comp`, in binding order."""
    out = []
    for b in comp.bindings:
        pset = b.inline if b.source is None else scenario.parameter_sets.get(b.source)
        if pset is None:
            continue
        for p in pset.parameters:
            out.append((b.prefix + p.name, p, pset.file))
    return out
