"""The time events an archive knows of: times where an input of the system jumps or changes its law.

The adaptive master (`harness.master.adaptive`) ends a step on each of them instead of stepping
across. The generic host knows no model: the events of a component come from the host plug-ins of
the system's FMUs (`harness.plugins`, `HostPlugin.time_events`), from the component's parameter
values as the run applies them (the FMUs' start values, the bound .ssv values, `--set`); to them
are added the start and end of every `InputOverride` of the run. A system without a plug-in has
only those.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from harness.master import InputOverride


class Prepared(Protocol):
    """What is read of a prepared archive (`harness.run.Prepared`)."""

    scenario: Any  # harness.ssp.Scenario
    loaded: Any  # harness.validate.LoadedModels
    parameters: Mapping[str, Sequence[tuple[str, object]]]
    plugins: Sequence[Any]  # harness.plugins.HostPlugin


def component_values(prep: Prepared, component: str) -> dict[str, object]:
    """Every variable's value of `component` as the run sets it (start values, then the bindings)."""
    comp = prep.scenario.components[component]
    model = prep.loaded.models[comp.source]
    values: dict[str, object] = {v.name: v.start for v in model.variables.values() if v.start is not None}
    values.update(dict(prep.parameters.get(component, [])))
    return values


def archive_events(
    prep: Prepared, overrides: Iterable[InputOverride] = (), extra: Iterable[tuple[str, str, object]] = ()
) -> tuple[float, ...]:
    """The known time events of a prepared archive (module text), sorted; `extra`: parameter
    overrides (component, parameter, value) applied on top, as `simulate_prepared` takes them."""
    extra = list(extra)
    rules = [p.time_events for p in prep.plugins if hasattr(p, "time_events")]
    times: set[float] = set()
    if rules:
        for name, comp in prep.scenario.components.items():
            model = prep.loaded.models.get(comp.source)
            if model is None:
                continue
            values = component_values(prep, name)
            values.update({var: value for c, var, value in extra if c == name})
            for rule in rules:
                times.update(float(t) for t in rule(model.model_name, values))
    for o in overrides:
        times.add(float(o.t_start))
        if o.t_end is not None:
            times.add(float(o.t_end))
    return tuple(sorted(times))
