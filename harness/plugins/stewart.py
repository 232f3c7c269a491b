"""The Stewart platform's host plug-in (registered in `harness.plugins`): what the generic host
checks and reports for a system of this project's FMUs.

* guard rules: every limb length fed to a component with the stroke parameters `b1`, `b2` (the
  HydraulicActuator: L in [b2, b1 + b2]) may leave the stroke by at most the end-stop penetration
  at which the stop pushes back with `STOP_FORCE_FACTOR` times the largest force the cylinder can
  produce, `STOP_FORCE_FACTOR ps max(A1, A2) / k_stop`;
* warnings: components whose FMUs declare the shared geometry parameters
  (`fmus.common.geometry_table`: the plant's and the controllers' kinematics) with different values
  (a warning, not a problem: a study may give a controller a deliberately wrong geometry);
* metrics: the step metrics of the commanded pose axis (`harness.metrics.pose_step_metrics`) from
  the recorded platform and setpoint columns;
* time events: the command and feed-forward times the adaptive master ends its steps on
  (`harness.plugins.stewart_events`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from fmus.common.geometry_table import GEOMETRY_NAMES
from fmus.common.vocabulary import LIMB_LENGTH
from harness.errors import Problem
from harness.guards import RangeRule
from harness.master.protocols import Connection, VarInfo
from harness.metrics import PoseStepMetrics, is_pose_column, pose_step_metrics

#: The end stop may be penetrated until it pushes back with this multiple of the largest cylinder force.
STOP_FORCE_FACTOR = 10.0
#: The parameters of a component with a stroke (the HydraulicActuator's).
STROKE_PARAMETERS = ("b1", "b2", "k_stop", "ps", "A1", "A2")


def stroke_rules(
    variables: Mapping[str, Mapping[str, VarInfo]],
    parameters: Mapping[str, Sequence[tuple[str, object]]],
    connections: Sequence[Connection],
) -> list[RangeRule]:
    """The stroke rules of a system: `variables` by component, the bound `parameters` (later wins)."""
    rules = []
    for c in connections:
        comp_vars = variables.get(c.dst, {})
        if c.dst_var != LIMB_LENGTH or not set(STROKE_PARAMETERS) <= set(comp_vars):
            continue
        value = {n: v.start for n, v in comp_vars.items()}
        value.update(dict(parameters.get(c.dst, ())))
        try:
            b1, b2, k_stop, ps, a1, a2 = (float(value[n]) for n in STROKE_PARAMETERS)
        except (TypeError, ValueError):
            continue
        if not all(math.isfinite(x) for x in (b1, b2, k_stop, ps, a1, a2)) or k_stop <= 0:
            continue  # the component refuses such parameters itself
        margin = STOP_FORCE_FACTOR * ps * max(a1, a2) / k_stop
        rules.append(RangeRule(
            c.dst, c.src, c.src_var, b2 - margin, b1 + b2 + margin, (b2, b1 + b2),
            quantity="limb length", unit="m", range_name="stroke",
            why="by more than the end stops allow: the state left the reachable range (step too large or "
                "coupling unstable?)",
        ))
    return rules


def check_shared_geometry(scenario: object, loaded: object, params: Mapping[str, list]) -> list[Problem]:
    """Warnings: components whose FMUs declare the shared geometry parameters with different values
    (`scenario`: a `harness.ssp.Scenario`, `loaded`: `harness.validate.LoadedModels`)."""
    effective: list[tuple[str, dict[str, float]]] = []
    for comp in scenario.components.values():  # type: ignore[attr-defined]
        model = loaded.models.get(comp.source)  # type: ignore[attr-defined]
        if model is None or not all(n in model.variables for n in GEOMETRY_NAMES):
            continue
        values: dict[str, float] = {}
        for n in GEOMETRY_NAMES:
            try:
                values[n] = float(model.variables[n].start)  # type: ignore[arg-type]
            except (TypeError, ValueError):
                values[n] = math.nan
        for name, value in params.get(comp.name, []):
            if name in values:
                values[name] = float(value)
        effective.append((comp.name, values))
    warnings = []
    for name, values in effective[1:]:
        ref_name, ref = effective[0]
        differ = [
            n for n in GEOMETRY_NAMES if not math.isclose(values[n], ref[n], rel_tol=1e-12, abs_tol=1e-15)
        ]
        if differ:
            shown = ", ".join(f"{n} {values[n]:.9g} vs {ref[n]:.9g}" for n in differ[:3])
            warnings.append(
                Problem(scenario.ssd_file, f"Component {name}", f"its geometry differs from {ref_name}'s "  # type: ignore[attr-defined]
                        f"({shown}{', ...' if len(differ) > 3 else ''}): the two kinematics will not agree")
            )
    return warnings


class StewartPlugin:
    """The plug-in object (`harness.plugins.HostPlugin`)."""

    name = "stewart"

    @property
    def layout(self):  # noqa: ANN201 - harness.plot.Layout, imported with the figures only
        from harness.plugins.stewart_plot import LAYOUT

        return LAYOUT

    def guard_rules(self, variables, parameters, connections) -> list[RangeRule]:  # noqa: ANN001
        return stroke_rules(variables, parameters, connections)

    def warnings(self, scenario, loaded, parameters) -> list[Problem]:  # noqa: ANN001
        return check_shared_geometry(scenario, loaded, parameters)

    def keeps(self, column: str) -> bool:
        return is_pose_column(column)

    def time_events(self, model: str, values: Mapping[str, object]) -> list[float]:
        from harness.plugins.stewart_events import time_events

        return time_events(model, values)

    def metrics(self, samples: Mapping[str, np.ndarray]) -> PoseStepMetrics | None:
        cols = {c: v for c, v in samples.items() if is_pose_column(c)}
        if len(cols) < 3:
            return None
        try:
            return pose_step_metrics(cols)
        except ValueError:
            return None


PLUGIN = StewartPlugin()
