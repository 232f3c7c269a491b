"""Composition checks of a parsed archive against its FMUs; each returns a list of `Problem`s.

Checked before anything runs: every component's FMU exists and is a valid FMI 2.0 co-simulation
FMU whose binary is safe to load (`harness.binary_check`); every declared connector exists in the
FMU with the same kind, type and unit, and its unit is defined in `ssd:Units`; every connection
names declared connectors of existing components and goes from an output to an input of the same
type and unit; no input is fed twice; every bound parameter exists in the FMU as a settable
variable of the same type (Integers within 32 bits); a component has at most one ParameterBinding
(libcosim reads only the first); step-size hints are finite multiples of the base step; the
experiment has a positive step, a stop time after the start and a duration of at least one and at
most `MAX_STEPS` steps; component names are usable as CSV columns and in `--set`; and
(Gauss-Seidel) there is no algebraic loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from harness.binary_check import check_binary
from harness.errors import HarnessError, Problem
from harness.extract_cache import extract_fmu
from harness.fmu import ModelInfo, read_model
from harness.master import (
    Connection,
    VarInfo,
    describe_loop,
    find_algebraic_loops,
    gauss_seidel_order,
    timegrid,
)
from harness.master.connections import CheckedConnections, End, check_links
from harness.ssp import (
    ComponentDecl,
    ConnectionDecl,
    ExtractionBudget,
    Scenario,
    binding_parameters,
    is_file,
    resolve_source,
)

#: The longest run accepted (base steps): beyond this the step arithmetic or the run time is absurd.
MAX_STEPS = 10**9
_INT32 = (-(2**31), 2**31 - 1)

_KIND_CAUSALITY = {
    "input": "input",
    "output": "output",
    "parameter": "parameter",
    "calculatedParameter": "calculatedParameter",
}


@dataclass
class LoadedModels:
    """The FMUs of a scenario, extracted: by component source."""

    models: dict[str, ModelInfo]
    unzipdirs: dict[str, Path]


def _where(comp: ComponentDecl) -> str:
    return f"Component {comp.name} (line {comp.line})"


def load_models(
    scenario: Scenario, workdir: Path, budget: ExtractionBudget | None = None
) -> tuple[LoadedModels, list[Problem]]:
    """Extract and read each distinct FMU once (one file named by several spellings of its path is
    extracted once); a missing or broken FMU is a problem. `budget` limits all extraction together."""
    problems: list[Problem] = []
    loaded = LoadedModels({}, {})
    failed: set[str] = set()
    by_file: dict[Path, str] = {}
    budget = budget or ExtractionBudget()
    for i, comp in enumerate(scenario.components.values()):
        src = comp.source
        if src in loaded.models or src in failed:
            continue
        path = resolve_source(scenario.root, src)
        if path is None or not src:
            problems.append(
                Problem(scenario.ssd_file, _where(comp), f"source {src!r} is not a path inside the archive")
            )
            failed.add(src)
            continue
        if not is_file(path):
            problems.append(Problem(scenario.ssd_file, _where(comp), f"missing FMU {src}"))
            failed.add(src)
            continue
        same = by_file.get(path.resolve())
        if same is not None:
            if same in loaded.models:
                loaded.models[src], loaded.unzipdirs[src] = loaded.models[same], loaded.unzipdirs[same]
            else:
                failed.add(src)
            continue
        by_file[path.resolve()] = src
        label = scenario.file_label(src)
        try:
            unzip = extract_fmu(path, workdir / "fmus" / f"{i}", label, budget)
            model = read_model(unzip, label)
            check_binary(unzip, model.model_identifier, label)
            loaded.models[src] = model
            loaded.unzipdirs[src] = unzip
        except HarnessError as err:
            problems.append(err.problem)
            failed.add(src)
    return loaded, problems


def _unit_of(comp: ComponentDecl, var: str, info: VarInfo | None) -> str | None:
    conn = comp.connectors.get(var)
    if conn is not None and conn.unit:
        return conn.unit
    return info.unit if info is not None else None


def check_connectors(scenario: Scenario, loaded: LoadedModels) -> list[Problem]:
    """Declared connectors against the FMU variables; units against ssd:Units."""
    problems: list[Problem] = []
    f = scenario.ssd_file
    for comp in scenario.components.values():
        model = loaded.models.get(comp.source)
        for con in comp.connectors.values():
            where = f"Connector {comp.name}.{con.name} (line {con.line})"
            if con.unit and con.unit not in scenario.units:
                problems.append(Problem(f, where, f"unit {con.unit!r} is not defined in ssd:Units"))
            if model is None:
                continue
            info = model.variables.get(con.name)
            if info is None:
                problems.append(Problem(f, where, f"FMU {model.model_name} has no variable {con.name!r}"))
                continue
            if con.kind in _KIND_CAUSALITY and _KIND_CAUSALITY[con.kind] != info.causality:
                problems.append(
                    Problem(f, where, f"kind {con.kind} but the FMU variable is {info.causality}")
                )
            if con.type is not None and con.type != info.type:
                problems.append(Problem(f, where, f"type {con.type} but the FMU variable is {info.type}"))
            if con.unit and info.unit and con.unit != info.unit:
                problems.append(
                    Problem(f, where, f"unit {con.unit} but the FMU variable has unit {info.unit}")
                )
    return problems


def check_connections(
    scenario: Scenario, loaded: LoadedModels
) -> tuple[CheckedConnections, list[Problem]]:
    """Connections: existing declared connectors, output -> input, same type and unit, fed once
    (the rules of `harness.master.connections`, the one check the execution relies on)."""
    f = scenario.ssd_file

    def resolve(c: ConnectionDecl, element: str, connector: str) -> End | str | None:
        comp = scenario.components.get(element)
        if comp is None:
            return f"unknown component {element!r}"
        con = comp.connectors.get(connector)
        if con is None:
            return f"component {element} declares no connector {connector!r}"
        model = loaded.models.get(comp.source)
        info = model.variables.get(connector) if model else None
        if model is not None and info is None:
            return None  # reported by check_connectors
        causality = info.causality if info is not None else con.kind
        kind = con.type or (info.type if info else None)
        return End(f"{element}.{connector}", causality, kind, _unit_of(comp, connector, info))

    good, found = check_links(
        scenario.connections,
        lambda c: ((c.start_element, c.start_connector), (c.end_element, c.end_connector)),
        resolve,
        lambda c: f"the connection at line {c.line}",
    )
    problems = [Problem(f, f"Connection {c} (line {c.line})", why) for c, why in found]
    checked = CheckedConnections(
        Connection(c.start_element, c.start_connector, c.end_element, c.end_connector)
        for c in good
        if loaded.models.get(scenario.components[c.start_element].source) is not None
    )
    return checked, problems


def coerce(value: object, info: VarInfo) -> float | int | bool | str:
    """A bound or --set value converted to the FMU variable's type (ValueError if impossible)."""
    if info.type == "Real":
        if isinstance(value, bool):
            raise ValueError("a Boolean for a Real")
        return float(value)  # type: ignore[arg-type]
    if info.type in ("Integer", "Enumeration"):
        if isinstance(value, float) and not value.is_integer():
            raise ValueError(f"{value} is not an integer")
        number = int(value.strip()) if isinstance(value, str) else int(value)  # type: ignore[arg-type]
        if not _INT32[0] <= number <= _INT32[1]:
            raise ValueError(f"{number} is outside the 32-bit range of an FMI Integer")
        return number
    if info.type == "Boolean":
        if isinstance(value, str):
            v = value.strip().lower()
            if v not in ("true", "false", "1", "0"):
                raise ValueError(f"{value!r} is not a Boolean")
            return v in ("true", "1")
        return bool(value)
    return str(value)


def check_parameters(scenario: Scenario, loaded: LoadedModels) -> tuple[dict[str, list], list[Problem]]:
    """Bound parameters against the FMUs: {component: [(name, value)]} in binding order."""
    problems: list[Problem] = []
    values: dict[str, list] = {}
    for comp in scenario.components.values():
        if len(comp.bindings) > 1:
            problems.append(
                Problem(
                    scenario.ssd_file,
                    f"ParameterBindings of {comp.name}",
                    "more than one ParameterBinding (libcosim would apply only the first)",
                )
            )
        model = loaded.models.get(comp.source)
        out = values.setdefault(comp.name, [])
        for name, p, file in binding_parameters(scenario, comp):
            where = f"Parameter {p.name} (line {p.line})"
            if model is None:
                continue
            info = model.variables.get(name)
            if info is None:
                problems.append(
                    Problem(
                        file,
                        where,
                        f"FMU {model.model_name} of component {comp.name} has no variable {name!r}",
                    )
                )
                continue
            if info.causality not in ("parameter", "input") or info.variability == "constant":
                problems.append(
                    Problem(
                        file,
                        where,
                        f"{comp.name}.{name} is {info.causality}/"
                        f"{info.variability}, not a settable parameter",
                    )
                )
                continue
            if p.type != info.type:
                problems.append(Problem(file, where, f"type {p.type} but {comp.name}.{name} is {info.type}"))
                continue
            if p.unit and info.unit and p.unit != info.unit:
                problems.append(
                    Problem(file, where, f"unit {p.unit} but {comp.name}.{name} has unit {info.unit}")
                )
                continue
            out.append((name, coerce(p.value, info)))
    return values, problems


def check_experiment(label: str, start: float, stop: float | None, step: float | None) -> list[Problem]:
    """A positive finite step and a finite stop time after the start."""
    problems: list[Problem] = []
    if step is None:
        problems.append(
            Problem(label, "DefaultExperiment", "no step: give --step or osp:FixedStepAlgorithm baseStepSize")
        )
    elif not (math.isfinite(step) and step > 0):
        problems.append(Problem(label, "step", f"the step must be positive, got {step:g}"))
    if not math.isfinite(start):
        problems.append(Problem(label, "startTime", f"the start time must be finite, got {start}"))
    if stop is None:
        problems.append(Problem(label, "DefaultExperiment", "no stop time: give --stop-time or stopTime"))
    elif not math.isfinite(stop) or not stop > start:
        problems.append(
            Problem(label, "stopTime", f"the stop time {stop:g} is not after the start time {start:g}")
        )
    elif step is not None and math.isfinite(step) and step > 0 and math.isfinite(start):
        n = (stop - start) / step
        if timegrid.exceeds(step, stop - start, step):
            problems.append(
                Problem(label, "step", f"the step {step:g} s is longer than the run ({stop - start:g} s)")
            )
        elif not n <= MAX_STEPS:
            problems.append(
                Problem(label, "step", f"{n:.3g} steps of {step:g} s from {start:g} to {stop:g} s: more than "
                        f"the limit of {MAX_STEPS:g} steps")
            )
        elif not (stop + step > stop and start + step > start):
            problems.append(
                Problem(label, "step", f"the step {step:g} s is below the resolution of the times {stop:g} s")
            )
    return problems


def decimations(scenario: Scenario, step: float | None) -> tuple[dict[str, int], list[Problem]]:
    """Steps of each component in base steps, from osp:StepSizeHint (a multiple of the base step)."""
    problems: list[Problem] = []
    out: dict[str, int] = {}
    for comp in scenario.components.values():
        hint = comp.step_size_hint
        if hint is None or step is None or not step > 0 or not math.isfinite(step):
            continue
        ratio = hint / step
        if not (math.isfinite(ratio) and ratio <= MAX_STEPS):
            problems.append(
                Problem(scenario.ssd_file, _where(comp),
                        f"osp:StepSizeHint {hint:g} s is not a usable multiple of the step {step:g} s")
            )
            continue
        n = timegrid.whole_steps(hint, step)
        if n is None:
            problems.append(
                Problem(
                    scenario.ssd_file,
                    _where(comp),
                    f"osp:StepSizeHint {hint:g} s is not a multiple of the step {step:g} s",
                )
            )
            continue
        out[comp.name] = n
    return out, problems


@dataclass(frozen=True)
class ComponentShape:
    """A component as the dependency graph sees it: its name and its FMU's variables."""

    name: str
    variables: dict[str, VarInfo]


@dataclass
class Composition:
    """An archive's system checked against its FMUs (`check_composition`): the scenario, the loaded
    FMUs, the accepted connections, the bound parameters by component, the problems found."""

    scenario: Scenario
    loaded: LoadedModels
    connections: CheckedConnections
    parameters: dict[str, list]
    problems: list[Problem]

    def shapes(self) -> list[ComponentShape]:
        """The components whose FMU could be loaded, in declaration order."""
        return [
            ComponentShape(c.name, self.loaded.models[c.source].variables)
            for c in self.scenario.components.values()
            if c.source in self.loaded.models
        ]

    def loops(self) -> list[Problem]:
        """Algebraic loops (cycles of direct dependencies), one problem each."""
        return [
            Problem(self.scenario.ssd_file, "Connections", describe_loop(loop))
            for loop in find_algebraic_loops(self.shapes(), self.connections)  # type: ignore[arg-type]
        ]

    def order(self, algorithm: str = "gauss-seidel") -> list[str]:
        """The stepping order: Gauss-Seidel's when every FMU is loaded and there is no algebraic
        loop, else declaration order."""
        names = list(self.scenario.components)
        shapes = self.shapes()
        if algorithm != "gauss-seidel" or len(shapes) != len(names):
            return names
        try:
            return gauss_seidel_order(shapes, self.connections)  # type: ignore[arg-type]
        except HarnessError:
            return names


def check_composition(
    scenario: Scenario, workdir: Path, budget: ExtractionBudget | None = None
) -> Composition:
    """Every composition check that needs no run option: component names, the FMUs (extracted into
    `workdir`), the declared connectors, the connections, the bound parameters."""
    problems = list(scenario.problems)
    problems += check_names(scenario)
    loaded, found = load_models(scenario, workdir, budget)
    problems += found
    problems += check_connectors(scenario, loaded)
    connections, found = check_connections(scenario, loaded)
    problems += found
    parameters, found = check_parameters(scenario, loaded)
    problems += found
    return Composition(scenario, loaded, connections, parameters, problems)


def check_loops(scenario: Scenario, loaded: LoadedModels, connections: list[Connection]) -> list[Problem]:
    """Algebraic loops (cycles of direct dependencies), one problem each."""
    return Composition(scenario, loaded, CheckedConnections(connections), {}, []).loops()


def safe_column_name(name: str) -> str | None:
    """Why `name` cannot be (part of) a CSV column name, or None."""
    if not name or name != name.strip():
        return "empty or with leading/trailing blanks"
    bad = sorted({ch for ch in name if ch in ',"' or not ch.isprintable()})
    return f"contains {', '.join(repr(c) for c in bad)}" if bad else None


def check_names(scenario: Scenario) -> list[Problem]:
    """Component names usable as `component.variable` CSV columns and in `--set component.param=`."""
    problems = []
    for comp in scenario.components.values():
        why = safe_column_name(comp.name) or ("contains '.'" if "." in comp.name else None)
        if why:
            problems.append(
                Problem(scenario.ssd_file, _where(comp), f"component name {comp.name!r} {why}: it names "
                        "CSV columns (component.variable) and --set targets")
            )
    return problems
