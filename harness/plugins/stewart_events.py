"""The Stewart platform's known time events (the plug-in's `time_events`, `harness.plugins.stewart`):
times where an input of the system jumps or changes its law, read from a component's parameter
values through the FMUs' own parameter mappings (one source for what the parameters mean):

* Setpoint: `t_start` (and `t_start + duration` for the point-to-point profile);
* WrenchSetpoint: the edges of its trapezoid (start, end of the ramp up, start of the ramp down, end);
* Environment: the edges of the push, when its force is not zero;
* ForceController with the gravity feed-forward: `t_ff_start`, `t_ff_end`.

A contact's onset is a state event, not known in advance: the adaptive master's error control finds it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from fmus.common.vocabulary import ENVIRONMENT_MODEL, FORCE_CONTROLLER, SETPOINT_MODEL, WRENCH_SETPOINT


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


def time_events(model: str, values: Mapping[str, object]) -> list[float]:
    """The event times of a component of FMU model `model` with these parameter values ([] for a
    model without events, or an FMU of that name without our parameters)."""
    rule = EVENTS_OF_MODEL.get(model)
    if rule is None:
        return []
    try:
        return [float(t) for t in rule(values)]
    except (KeyError, ValueError, TypeError):
        return []
