"""Host plug-ins: the checks and figures a family of FMUs needs beyond the generic host.

The generic host (`harness.run`, `harness.validate`, the master) knows no model. A plug-in adds,
for a system made of the FMUs it knows (`HostPlugin`):

* `guard_rules`: ranges a connected input must stay within (`harness.guards.RangeRule`), checked at
  every communication point by the plausibility guard;
* `warnings`: composition warnings of `harness run` / `harness validate`;
* `keeps` / `metrics`: the recorded columns its metrics read, and the metrics of a run, computed
  from the run's own samples (printed in the summary, `RunResult.metrics`);
* `layout`: the figure layout of `--plot` (`harness.plot.Layout`; without a plug-in, one panel per
  variable and unit);
* `time_events` (optional): the known time events of a component of one of its models, from its
  parameter values (`harness.time_events`: the adaptive master ends a step on each).

Registration is here, in `REGISTERED`: a plug-in module and the FMU model names (`modelName` of
modelDescription.xml) it knows. A plug-in is imported only for a system with one of them, so a
system of other FMUs runs with none loaded.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from harness.errors import Problem
from harness.master.protocols import Connection, VarInfo


class RunMetrics(Protocol):
    """What a plug-in's metrics offer the run summary."""

    axis: str

    def summary(self) -> str: ...


class HostPlugin(Protocol):
    name: str

    def guard_rules(
        self,
        variables: Mapping[str, Mapping[str, VarInfo]],
        parameters: Mapping[str, Sequence[tuple[str, object]]],
        connections: Sequence[Connection],
    ) -> list[Any]:
        """`harness.guards.RangeRule`s of a system: `variables` by component, the bound
        `parameters` (later wins), the connections."""
        ...

    def warnings(self, scenario: Any, loaded: Any, parameters: Mapping[str, list]) -> list[Problem]:
        """Warnings about the composition (`harness.ssp.Scenario`, `harness.validate.LoadedModels`)."""
        ...

    def keeps(self, column: str) -> bool:
        """Whether `metrics` reads the recorded column `column`."""
        ...

    def metrics(self, samples: Mapping[str, np.ndarray]) -> RunMetrics | None:
        """The run's metrics from its recorded samples (`time` and the kept columns), or None."""
        ...

    @property
    def layout(self) -> Any:
        """The `harness.plot.Layout` of its systems' figures."""
        ...

    def time_events(self, model: str, values: Mapping[str, object]) -> list[float]:
        """Optional: the times where a component of FMU model `model` with these parameter values
        jumps or changes its law ([] when none or not its model)."""
        ...


@dataclass(frozen=True)
class Registration:
    """A plug-in: its module (defining `PLUGIN`) and the FMU model names it applies to."""

    module: str
    models: frozenset[str]


#: The registered plug-ins. The Stewart platform's model names are those of
#: `fmus.common.vocabulary.MODELS` (tests/unit/test_host_plugins.py checks that they agree).
REGISTERED: tuple[Registration, ...] = (
    Registration(
        "harness.plugins.stewart",
        frozenset({"PlatformDynamics", "HydraulicActuator", "Setpoint", "RateController", "ForceController",
                   "Environment", "WrenchSetpoint"}),
    ),
)


def plugins_for(model_names: Iterable[str]) -> list[HostPlugin]:
    """The plug-ins (imported now) of a system made of FMUs with these model names."""
    names = set(model_names)
    return [importlib.import_module(r.module).PLUGIN for r in REGISTERED if r.models & names]
