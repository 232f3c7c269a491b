"""The time events an archive knows of: times where an input of the system jumps or changes its law.

The adaptive master (`harness.master.adaptive`) ends a step on each of them instead of stepping
across. They are read from the components' parameter values as the run applies them (the FMUs'
start values, the bound .ssv values, `--set`), through the FMUs' own parameter mappings (one
source for what the parameters mean), per model:

* Setpoint: `t_start` (and `t_start + duration` for the point-to-point profile);
* WrenchSetpoint: the edges of its trapezoid (start, end of the ramp up, start of the ramp down, end);
* Environment: the edges of the push, when its force is not zero;
* ForceController with the gravity feed-forward: `t_ff_start`, `t_ff_end`;

and the start and end of every `InputOverride` of the run. A contact's onset is a state event, not
known in advance: the error control finds it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING

from fmus.common.vocabulary import ENVIRONMENT_MODEL, FORCE_CONTROLLER, SETPOINT_MODEL, WRENCH_SETPOINT

if TYPE_CHECKING:
    from harness.master import InputOverride
    from harness.run import Prepared


def _trapezoid(start: float, duration: float, rise: float) -> list[float]:
    return [start, start + rise, start + duration - rise, start + duration]


def _setpoint(values: Mapping[str, object]) -> list[float]:
    from fmus.controllers.setpoint.setpoint import SMOOTH
    from fmus.controllers.setpoint.table import setpoint_parameters

    p = setpoint_parameters(values)
    return [p.t_start, p.t_start + p.duration] if p.profile == SMOOTH else [p.t_start]


def _wrench_setpoint(values: Mapping[str, object]) -> list[float]:
    from fmus.controllers.wrench_setpoint.table import command_profile

    return _trapezoid(*command_profile(values)[1])


def _environment(values: Mapping[str, object]) -> list[float]:
    from fmus.environment.table import push_schedule

    push = push_schedule(values)
    return [] if push.magnitude == 0.0 else _trapezoid(push.start, push.duration, push.rise)


def _force_controller(values: Mapping[str, object]) -> list[float]:
    from fmus.controllers.force_controller.table import force_settings

    options = force_settings(values)[2]
    return [options.t_ff_start, options.t_ff_end] if options.gravity_ff else []


#: model name -> the event times from its parameter values
EVENTS_OF_MODEL: dict[str, Callable[[Mapping[str, object]], list[float]]] = {
    SETPOINT_MODEL.name: _setpoint,
    WRENCH_SETPOINT.name: _wrench_setpoint,
    ENVIRONMENT_MODEL.name: _environment,
    FORCE_CONTROLLER.name: _force_controller,
}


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
    times: set[float] = set()
    for name, comp in prep.scenario.components.items():
        model = prep.loaded.models.get(comp.source)
        rule = EVENTS_OF_MODEL.get(model.model_name) if model else None
        if rule is None:
            continue
        values = component_values(prep, name)
        values.update({var: value for c, var, value in extra if c == name})
        try:
            times.update(float(t) for t in rule(values))
        except (KeyError, ValueError, TypeError):  # an FMU of that name without our parameters
            continue
    for o in overrides:
        times.add(float(o.t_start))
        if o.t_end is not None:
            times.add(float(o.t_end))
    return tuple(sorted(times))
