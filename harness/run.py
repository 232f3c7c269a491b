"""Library entry points behind the CLI: `run_scenario`, `validate_archive`, `describe_archive`."""

from __future__ import annotations

import fnmatch
import math
import tempfile
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from harness import signals
from harness.errors import HarnessError, Problem, ProblemsError, say
from harness.guards import PlausibilityGuard
from harness.master import (
    ALGORITHMS,
    COUPLINGS,
    DEFAULT_COUPLING,
    DEFAULT_FEEDTHROUGH,
    FEEDTHROUGH_MODES,
    NUMERIC,
    Execution,
    InputOverride,
    make_coupling,
    n_steps_for,
    resolve_coupling,
    timegrid,
)
from harness.master.adaptive import AdaptiveMaster, AdaptiveSettings, AdaptiveStats
from harness.master.connections import CheckedConnections
from harness.master.error_estimate import DEFAULT_ESTIMATE, ESTIMATES
from harness.master.step_control import QUANTA_PER_STEP, STEP_CONTROLLERS
from harness.plugins import HostPlugin, RunMetrics, plugins_for
from harness.recorder import Recorder
from harness.results import output_format
from harness.ssp import MAX_UNPACKED_BYTES, ExtractionBudget, Scenario, open_archive, read_scenario
from harness.validate import (
    Composition,
    LoadedModels,
    check_composition,
    check_experiment,
    coerce,
    decimations,
    safe_column_name,
)

#: `--step` may exceed the archive's base step (the largest step its accuracy was established for,
#: README "Scenarios") with a warning up to this factor, the largest the accuracy study measured
#: (README "The co-simulation against a monolithic reference"); beyond it nothing supports the result.
MAX_STEP_FACTOR = 10.0


@dataclass
class RunOptions:
    """Options of a run; None = take the value from the archive's DefaultExperiment."""

    stop_time: float | None = None
    step: float | None = None
    algorithm: str = "gauss-seidel"
    #: input coupling (harness.coupling.COUPLINGS); "zoh" = hold the published values, "auto" = the
    #: algorithms' own (the midpoint for both)
    coupling: str = DEFAULT_COUPLING
    #: "resolve": feed-through outputs re-read at every communication point (harness.master.algorithms);
    #: "off": read after doStep only, as libcosim and Ecos do
    feedthrough: str = DEFAULT_FEEDTHROUGH
    output: Path | None = None
    interval: float | None = None
    variables: Sequence[str] | None = None
    sets: Sequence[str] = ()
    plot: Path | None = None
    progress: bool = True
    events: Sequence[InputOverride] = ()
    max_archive_bytes: int = MAX_UNPACKED_BYTES
    #: error-controlled steps (harness.master.adaptive) when given: the tolerance of the local error
    #: estimate; the first step is `step` (the archive's base step by default)
    tolerance: float | None = None
    min_step: float | None = None
    max_step: float | None = None
    error_estimate: str = DEFAULT_ESTIMATE
    #: "pi" (default) or "i": the step controller (harness.master.step_control)
    step_controller: str = "pi"
    #: fixed-point iterations per macro step (harness.master.adaptive), 0 = explicit coupling
    iterations: int = 0


@dataclass
class RunResult:
    """What a run produced; on failure the StepFailedError carries the partial result as `.result`."""

    output: Path
    columns: list[str]
    rows: int
    n_steps: int
    steps_done: int
    start_time: float
    end_time: float
    step: float
    algorithm: str
    order: list[str]
    wall_time: float
    real_time_factor: float
    metrics: RunMetrics | None = None  # from the host plug-in of the system's FMUs, if any
    plot: Path | None = None
    units: dict[str, str | None] | None = None  # column -> modelDescription unit
    coupling: str = DEFAULT_COUPLING
    feedthrough: str = DEFAULT_FEEDTHROUGH
    adaptive: AdaptiveStats | None = None  # the step statistics of an adaptive run


@dataclass
class Prepared:
    """A read and checked archive, ready to instantiate: its `composition` (`harness.validate`), the
    parameters to set (the bound ones, then `--set`), the experiment and what a run records."""

    path: Path
    composition: Composition
    parameters: dict[str, list[tuple[str, object]]]
    decimation: dict[str, int]
    start: float
    stop: float | None
    step: float | None
    variables: list[tuple[str, str]]
    problems: list[Problem] = field(default_factory=list)
    warnings: list[Problem] = field(default_factory=list)
    #: the host plug-ins of the system's FMUs (`harness.plugins`)
    plugins: list[HostPlugin] = field(default_factory=list)

    @property
    def scenario(self) -> Scenario:
        return self.composition.scenario

    @property
    def loaded(self) -> LoadedModels:
        return self.composition.loaded

    @property
    def connections(self) -> CheckedConnections:
        return self.composition.connections

    def order(self, algorithm: str = "gauss-seidel") -> list[str]:
        """The stepping order of `algorithm` (`Composition.order`)."""
        return self.composition.order(algorithm)


def _parse_set(spec: str, composition: Composition) -> tuple[str, str, object]:
    if "=" not in spec or "." not in spec.split("=", 1)[0]:
        raise HarnessError("expected component.parameter=value", "--set", spec)
    target, raw = spec.split("=", 1)
    comp_name, var = target.split(".", 1)
    comp = composition.scenario.components.get(comp_name)
    if comp is None:
        raise HarnessError(f"unknown component {comp_name!r}", "--set", spec)
    model = composition.loaded.models.get(comp.source)
    if model is None:
        raise HarnessError(f"the FMU of {comp_name} could not be loaded", "--set", spec)
    info = model.variables.get(var)
    if info is None:
        raise HarnessError(
            f"FMU {model.model_name} of component {comp_name} has no variable {var!r}", "--set", spec
        )
    if info.causality not in ("parameter", "input") or info.variability == "constant":
        raise HarnessError(f"{comp_name}.{var} is {info.causality}, not a settable parameter", "--set", spec)
    try:
        value = coerce(raw.strip() if info.type in ("Boolean", "Integer", "String") else float(raw), info)
    except (ValueError, OverflowError) as err:
        why = f" ({err})" if "range" in str(err) else ""
        raise HarnessError(f"{raw!r} is not a valid {info.type} value{why}", "--set", spec) from None
    return comp_name, var, value


def _select_variables(
    patterns: Sequence[str] | None, composition: Composition
) -> tuple[list[tuple[str, str]], list[Problem]]:
    """Recorded variables: `component.variable` names or fnmatch patterns (`platform.L[[]*`
    matches the limb lengths); default all outputs."""
    allv = []
    for comp in composition.scenario.components.values():
        model = composition.loaded.models.get(comp.source)
        if model is not None:
            allv.extend((comp.name, v.name, v) for v in model.variables.values())
    if not patterns:
        return [(c, n) for c, n, v in allv if v.causality == "output" and v.type in NUMERIC], []
    chosen: list[tuple[str, str]] = []
    problems = []
    for pat in patterns:
        # an exact name first: FMI vector names such as L[1] are fnmatch character classes
        hits = [(c, n) for c, n, v in allv if f"{c}.{n}" == pat and v.type in NUMERIC] or [
            (c, n) for c, n, v in allv if fnmatch.fnmatchcase(f"{c}.{n}", pat) and v.type in NUMERIC
        ]
        if not hits:
            problems.append(Problem("--variables", pat, "matches no numeric variable of the system"))
        chosen.extend(h for h in hits if h not in chosen)
    return _csv_safe(chosen, problems)


def _csv_safe(
    chosen: list[tuple[str, str]], problems: list[Problem]
) -> tuple[list[tuple[str, str]], list[Problem]]:
    """Refuse recorded variables whose names would break the CSV header."""
    for comp, var in chosen:
        why = safe_column_name(var)
        if why:
            problems.append(Problem("--variables", f"{comp}.{var}", f"cannot be a CSV column: {why}"))
    return chosen, problems


def prepare(path: Path, workdir: Path, options: RunOptions) -> Prepared:
    """Extract, read and check the archive at `path`; the problems found are in `Prepared.problems`."""
    budget = ExtractionBudget(options.max_archive_bytes)
    root = open_archive(path, workdir, budget=budget)
    scenario = read_scenario(root, path.name)
    composition = check_composition(scenario, workdir, budget)
    loaded = composition.loaded
    problems = list(composition.problems)
    params = {name: list(values) for name, values in composition.parameters.items()}
    for spec in options.sets:
        try:
            comp, var, value = _parse_set(spec, composition)
        except HarnessError as err:
            problems.append(err.problem)
            continue
        params.setdefault(comp, []).append((var, value))
    start = scenario.start_time if scenario.start_time is not None else 0.0
    stop = options.stop_time if options.stop_time is not None else scenario.stop_time
    step = options.step if options.step is not None else scenario.step_size
    exp_label = "options" if options.stop_time is not None or options.step is not None else scenario.ssd_file
    problems += check_experiment(exp_label, start, stop, step)
    warnings = _step_advice(options.step, scenario, problems)
    plugins = plugins_for(m.model_name for m in loaded.models.values())
    for plugin in plugins:
        warnings += plugin.warnings(scenario, loaded, params)
    dec, found = decimations(scenario, step)
    problems += found
    if options.algorithm not in ALGORITHMS:
        problems.append(
            Problem("--algorithm", options.algorithm, f"unknown algorithm (one of {', '.join(ALGORITHMS)})")
        )
    if options.coupling not in COUPLINGS:
        problems.append(
            Problem("--coupling", options.coupling, f"unknown coupling (one of {', '.join(COUPLINGS)})")
        )
    if options.feedthrough not in FEEDTHROUGH_MODES:
        problems.append(Problem("--feedthrough", options.feedthrough,
                                f"unknown mode (one of {', '.join(FEEDTHROUGH_MODES)})"))
    if options.algorithm == "gauss-seidel":
        problems += composition.loops()
    variables, found = _select_variables(options.variables, composition)
    problems += found
    problems += _adaptive_problems(options, step)
    if (options.interval is not None and step is not None and step > 0
            and timegrid.whole_steps(options.interval, step) is None):
        problems.append(
            Problem(
                "--interval",
                f"{options.interval:g}",
                f"the output interval must be a positive multiple of the step {step:g} s",
            )
        )
    return Prepared(path, composition, params, dec, start, stop, step, variables, problems, warnings, plugins)


def _step_advice(step: float | None, scenario: Scenario, problems: list[Problem]) -> list[Problem]:
    """`--step` against the archive's base step (see MAX_STEP_FACTOR): a warning or a problem."""
    base = scenario.step_size
    if step is None or base is None or not (math.isfinite(step) and math.isfinite(base) and base > 0):
        return []
    factor = step / base
    if timegrid.exceeds(step, MAX_STEP_FACTOR * base, base):
        problems.append(
            Problem("--step", f"{step:g}", f"{factor:.3g} x the archive's base step {base:g} s, the "
                    f"largest step its accuracy was established for; more than {MAX_STEP_FACTOR:g} x is "
                    "outside every measured case (give --step at most "
                    f"{MAX_STEP_FACTOR * base:g} s)")
        )
        return []
    if timegrid.exceeds(step, base, base):
        return [Problem("--step", f"{step:g}", f"{factor:.3g} x the archive's base step {base:g} s, the "
                        "largest step its accuracy was established for: expect a larger error, and the "
                        "Jacobi coupling may be unstable")]
    return []


def validate_archive(
    path: Path | str, options: RunOptions | None = None, warnings: list[Problem] | None = None
) -> list[Problem]:
    """Every check of `harness run`, without running, and every binary loaded (instantiated and
    freed) in a child process (`harness.load_check`): the list of problems (empty = valid)."""
    from harness.load_check import check_loading

    options = options or RunOptions()
    with tempfile.TemporaryDirectory(prefix="harness_") as tmp:
        try:
            prep = prepare(Path(path), Path(tmp), options)
        except ProblemsError as err:
            return err.problems
        except HarnessError as err:
            return [err.problem]
        seen: dict[Path, str] = {}
        for src, unzipdir in prep.loaded.unzipdirs.items():
            seen.setdefault(unzipdir, prep.scenario.file_label(src))
        items = [(label, unzipdir, prep.loaded.models) for unzipdir, label in seen.items()]
        if warnings is not None:
            warnings.extend(prep.warnings)
        return prep.problems + check_loading(items)


def describe_archive(path: Path | str) -> str:
    """Components (FMU, step), parameters, connections and the Gauss-Seidel order, as text."""
    with tempfile.TemporaryDirectory(prefix="harness_") as tmp:
        prep = prepare(Path(path), Path(tmp), RunOptions())
        sc = prep.scenario
        lines = [f"system {sc.name}: {len(sc.components)} components, {len(sc.connections)} connections"]
        lines.append(
            f"experiment: start {prep.start:g} s, stop {prep.stop if prep.stop is not None else '-'} s, "
            f"step {prep.step if prep.step is not None else '-'} s"
        )
        lines.append(
            "step mode: fixed at the base step (error-controlled with `harness run --tolerance`; known time "
            f"events: {', '.join(f'{t:g}' for t in archive_time_events(prep)) or 'none'} s)"
        )
        lines.append("components:")
        for comp in sc.components.values():
            model = prep.loaded.models.get(comp.source)
            every = prep.decimation.get(comp.name, 1)
            lines.append(
                f"  {comp.name}: {model.model_name if model else '?'} ({comp.source})"
                + (f", steps every {every} base steps" if every > 1 else "")
            )
            if model:
                n_in = sum(v.causality == "input" for v in model.variables.values())
                n_out = sum(v.causality == "output" for v in model.variables.values())
                lines.append(
                    f"    {n_in} inputs, {n_out} outputs, {len(comp.connectors)} connectors declared"
                )
            for name, value in prep.parameters.get(comp.name, []):
                lines.append(f"    parameter {name} = {value!r}")
        lines.append("connections:")
        lines.extend(f"  {c}" for c in prep.connections)
        lines.append(f"gauss-seidel order: {', '.join(prep.order())}")
        if prep.problems:
            lines.append(f"{len(prep.problems)} problem(s):")
            lines.extend(f"  {p}" for p in prep.problems)
        return "\n".join(lines)


def archive_time_events(prep: Prepared) -> tuple[float, ...]:
    """The known time events of a prepared archive (`harness.time_events`)."""
    from harness.time_events import archive_events

    return archive_events(prep)


def default_output(path: Path) -> Path:
    """`<archive name without .ssp>.csv` next to the archive."""
    name = path.name[:-4] if path.name.lower().endswith(".ssp") else path.name
    return path.parent / f"{name}.csv"


@dataclass
class Outcome:
    """What `simulate_prepared` did: the execution (its step counter `k`), the error that stopped
    it (None if it ran to the end) and the wall time of initialisation and stepping."""

    execution: Execution
    error: HarnessError | None
    wall_time: float
    order: list[str]
    adaptive: AdaptiveStats | None = None


@dataclass(frozen=True)
class Simulation:
    """How one prepared archive is simulated: the base step and stop time, the algorithm, its
    coupling and feed-through mode, the scenario events, the parameter overrides (component,
    parameter, value), applied after the archive's parameters, and the error-controlled steps
    (`adaptive`, from `RunOptions.tolerance` and its companions; None: fixed steps of `step`)."""

    step: float
    stop_time: float
    algorithm: str = "gauss-seidel"
    coupling: str = DEFAULT_COUPLING
    feedthrough: str = DEFAULT_FEEDTHROUGH
    events: Sequence[InputOverride] = ()
    overrides: Sequence[tuple[str, str, object]] = ()
    adaptive: AdaptiveSettings | None = None

    @classmethod
    def of(cls, prep: Prepared, options: RunOptions) -> Simulation:
        """The simulation `options` ask for on `prep` (its step and stop time already resolved)."""
        assert prep.step is not None and prep.stop is not None
        return cls(prep.step, prep.stop, options.algorithm, options.coupling, options.feedthrough,
                   tuple(options.events), adaptive=adaptive_settings(prep, options))


def simulate_prepared(
    prep: Prepared,
    simulation: Simulation,
    observers: Sequence[object] = (),
    on_initialized: Callable[[], None] | None = None,
    outputs: Sequence[object] = (),
) -> Outcome:
    """Instantiate the components of a prepared archive, apply its parameters (then the
    simulation's overrides), initialise, step to the stop time and terminate; `on_initialized` is
    called between the initialisation and the first step. With `simulation.adaptive` the steps are
    error-controlled (`harness.master.adaptive`; `outputs`: observers sampled only at the output
    times), else fixed (`outputs` are then plain observers).

    The shared core of `run_scenario` and the sweep's tasks. Raises HarnessError before anything
    runs on a bad step or stop time; a failure while running is returned in `Outcome.error`.
    """
    with signals.simulating():
        return _simulate(prep, simulation, observers, on_initialized, outputs)


def _simulate(
    prep: Prepared,
    sim: Simulation,
    observers: Sequence[object],
    on_initialized: Callable[[], None] | None,
    outputs: Sequence[object] = (),
) -> Outcome:
    from harness.fmu import FmuSlave

    step, stop_time = sim.step, sim.stop_time
    problems = check_experiment(prep.scenario.label, prep.start, stop_time, step)
    decimation, found = decimations(prep.scenario, step)
    problems += found
    if problems:
        raise ProblemsError(problems)
    parameters = {name: list(values) for name, values in prep.parameters.items()}
    for comp, var, value in sim.overrides:
        parameters.setdefault(comp, []).append((var, value))
    slaves: list[FmuSlave] = []
    try:
        for comp in prep.scenario.components.values():
            unzipdir, model = prep.loaded.unzipdirs[comp.source], prep.loaded.models[comp.source]
            slaves.append(FmuSlave(comp.name, unzipdir, model))
        for s in slaves:
            for name, value in parameters.get(s.name, []):
                s.set_value(name, value)
    except BaseException:
        for s in slaves:
            s.free()
        raise
    coupling = make_coupling(resolve_coupling(sim.coupling, sim.algorithm))
    master = ALGORITHMS[sim.algorithm](coupling, sim.feedthrough)
    ex = Execution(slaves, prep.connections, step, prep.start, master, decimation)
    variables = {s.name: s.variables for s in slaves}
    rules = [rule for plugin in prep.plugins
             for rule in plugin.guard_rules(variables, parameters, prep.connections)]
    ex.add_observer(PlausibilityGuard(rules))
    for observer in (*observers, *outputs):
        ex.add_observer(observer)
    for event in sim.events:
        ex.add_manipulator(event)
    error: HarnessError | None = None
    stats: AdaptiveStats | None = None
    wall0 = _time.perf_counter()
    try:
        ex.initialize(stop_time)
        if on_initialized is not None:
            on_initialized()
        if sim.adaptive is None:
            ex.run(n_steps_for(prep.start, stop_time, step))
        else:
            adaptive_master = AdaptiveMaster(ex, sim.adaptive, outputs)
            stats = adaptive_master.stats
            adaptive_master.run(stop_time)
    except HarnessError as err:
        error = err
    finally:
        ex.terminate()
    if stats is not None and stats.end_time == 0.0:
        stats.end_time = stats.steps[-1][0] if stats.steps else prep.start
    return Outcome(ex, error, _time.perf_counter() - wall0, list(master.order), stats)


def check_outputs(path: Path, output: Path, plot: Path | None) -> None:
    """Refuse an output or plot that is an input of the run (the archive, or a file inside a folder
    archive), a folder, or a plot format matplotlib cannot write."""
    archive = path.resolve()
    for option, target in (("--output", output), ("--plot", plot)):
        if target is None:
            continue
        where = target.resolve()
        if where == archive:
            raise HarnessError(f"{target} is the archive itself, an input of the run", option)
        if archive.is_dir() and where.is_relative_to(archive):
            raise HarnessError(f"{target} is inside the archive folder {path}, an input of the run", option)
        if where.is_dir():
            raise HarnessError(f"{target} is a folder, not a file", option)
    output_format(output)  # a known extension, its optional dependency installed
    if plot is not None:
        if output.resolve() == plot.resolve():
            raise HarnessError("the plot would overwrite the CSV output", "--plot", str(plot))
        from harness.plot import check_plot_path

        check_plot_path(plot)


def run_scenario(
    path: Path | str, options: RunOptions | None = None, on_initialized: Callable[[], None] | None = None
) -> RunResult:
    """Check, initialise and run an SSP archive; record to CSV as it goes; return the summary
    (`on_initialized`: called once the components are initialised, before the first step).

    Raises HarnessError (ProblemsError) before anything runs if the archive has problems, and
    StepFailedError (with `.result`, the partial RunResult; its `output` is `<stem>.partial.csv`)
    if a component fails mid-run, RunInterruptedError likewise on a signal. The CSV appears under
    its name only when the run completed (see harness.recorder).
    """
    options = options or RunOptions()
    path = Path(path)
    output = Path(options.output) if options.output is not None else default_output(path)
    check_outputs(path, output, Path(options.plot) if options.plot is not None else None)
    with tempfile.TemporaryDirectory(prefix="harness_") as tmp:
        prep = prepare(path, Path(tmp), options)
        if prep.problems:
            raise ProblemsError(prep.problems)
        for warning in prep.warnings:
            say(f"harness: warning: {warning}")
        assert prep.step is not None and prep.stop is not None
        n_steps = n_steps_for(prep.start, prep.stop, prep.step)
        simulation = Simulation.of(prep, options)
        adaptive = simulation.adaptive is not None
        every = (1 if options.interval is None or adaptive
                 else timegrid.whole_steps(options.interval, prep.step))
        # the columns the metrics read, or every column for a plot: kept from the run's own samples
        plugins = prep.plugins
        keep = ((lambda column: True) if options.plot is not None
                else (lambda column: any(p.keeps(column) for p in plugins)))
        recorder = Recorder(output, prep.variables, every, keep=keep)
        observers: list[object] = [] if adaptive else [recorder]
        if options.progress and not adaptive:
            from harness.master.observers import ProgressBar

            observers.append(ProgressBar(n_steps))
        try:
            outcome = simulate_prepared(prep, simulation, observers, on_initialized,
                                        outputs=[recorder] if adaptive else ())
        except BaseException:
            recorder.discard()
            raise
        written = recorder.commit(outcome.error is None)
    steps_done = outcome.execution.k
    end_time = outcome.execution.time(steps_done)
    if outcome.adaptive is not None:
        n_steps = steps_done = outcome.adaptive.accepted
        end_time = outcome.adaptive.end_time
    result = RunResult(
        written or recorder.partial_path,
        recorder.columns,
        recorder.rows,
        n_steps,
        steps_done,
        prep.start,
        end_time,
        prep.step,
        options.algorithm,
        outcome.order,
        outcome.wall_time,
        outcome.wall_time / (end_time - prep.start) if end_time > prep.start else math.inf,
        coupling=resolve_coupling(options.coupling, options.algorithm),
        feedthrough=options.feedthrough,
        adaptive=outcome.adaptive,
    )
    samples = recorder.samples()
    if written is not None and recorder.rows >= 2:
        result.metrics = next((m for p in prep.plugins if (m := p.metrics(samples)) is not None), None)
    result.units = column_units(prep)
    if options.plot is not None and written is not None and recorder.rows >= 1:
        from harness.plot import GENERIC, plot_columns

        layout = prep.plugins[0].layout if prep.plugins else GENERIC
        result.plot = plot_columns(samples, Path(options.plot), result.metrics, result.units, path.name,
                                   layout)
    if outcome.error is not None:
        outcome.error.result = result  # type: ignore[attr-defined]
        raise outcome.error
    return result


def column_units(prepared: Prepared) -> dict[str, str | None]:
    """`component.variable` -> the modelDescription unit of every recorded column of a prepared run."""
    out: dict[str, str | None] = {}
    for comp, var in prepared.variables:
        model = prepared.loaded.models[prepared.scenario.components[comp].source]
        out[f"{comp}.{var}"] = model.variables[var].unit
    return out


def adaptive_settings(
    prep: Prepared, options: RunOptions, overrides: Sequence[tuple[str, str, object]] = ()
) -> AdaptiveSettings | None:
    """The adaptive master's settings of a run (None: fixed steps): `options.tolerance`, the first
    step `prep.step`, the archive's known time events (`harness.time_events`)."""
    if options.tolerance is None:
        return None
    from harness.time_events import archive_events

    assert prep.step is not None
    first = prep.step
    if options.max_step is not None:
        first = min(first, options.max_step)
    if options.min_step is not None:
        first = max(first, options.min_step)
    return AdaptiveSettings(
        tolerance=options.tolerance,
        first_step=first,
        min_step=options.min_step,
        max_step=options.max_step,
        estimate=options.error_estimate,
        events=archive_events(prep, (), overrides),
        output_interval=options.interval,
        pi=options.step_controller == "pi",
        iterations=options.iterations,
    )


def _adaptive_problems(options: RunOptions, step: float | None) -> list[Problem]:
    """The adaptive options checked: a positive finite tolerance, steps that fit together."""
    problems = []
    if options.tolerance is None:
        for name, value in (("--min-step", options.min_step), ("--max-step", options.max_step)):
            if value is not None:
                problems.append(Problem(name, f"{value:g}", "needs --tolerance (error-controlled steps)"))
        return problems
    if not (math.isfinite(options.tolerance) and options.tolerance > 0):
        problems.append(Problem("--tolerance", f"{options.tolerance:g}", "must be positive and finite"))
    if options.step_controller not in STEP_CONTROLLERS:
        problems.append(Problem("--step-controller", options.step_controller,
                                f"unknown controller (one of {', '.join(STEP_CONTROLLERS)})"))
    if options.error_estimate not in ESTIMATES:
        problems.append(Problem("--error-estimate", options.error_estimate,
                                f"unknown estimate (one of {', '.join(ESTIMATES)})"))
    lo, hi = options.min_step, options.max_step
    for name, value in (("--min-step", lo), ("--max-step", hi)):
        if value is not None and not (math.isfinite(value) and value > 0):
            problems.append(Problem(name, f"{value:g}", "must be positive and finite"))
    if lo is not None and hi is not None and lo > 0 and timegrid.exceeds(lo, hi, hi):
        problems.append(Problem("--min-step", f"{lo:g}", f"larger than --max-step {hi:g}"))
    quantum = step / QUANTA_PER_STEP if step is not None and step > 0 else None
    if quantum is not None and lo is not None and lo > 0 and timegrid.exceeds(quantum, lo, quantum):
        problems.append(Problem("--min-step", f"{lo:g}", f"below the adaptive time grid (the first step "
                                f"{step:g} s / {QUANTA_PER_STEP})"))
    return problems
