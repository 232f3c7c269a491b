"""A stand-in for what the recorder uses of harness.master.Execution (no components, no FMI)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_DTYPES = {"Real": np.float64, "Integer": np.int32, "Boolean": np.int32}  # as the FMI value blocks


@dataclass
class Var:
    type: str = "Real"
    unit: str | None = None
    causality: str = "output"


class Component:
    def __init__(self, variables: dict[str, Var]) -> None:
        self.variables = variables


class StandInExecution:
    """`spec`: component -> [(variable, type, unit)]; each component's values of one FMI type are
    one array (like the master's output blocks), set by `publish`."""

    def __init__(self, spec: dict[str, list[tuple[str, str, str | None]]]) -> None:
        self.by_name = {c: Component({v: Var(t, u) for v, t, u in vs}) for c, vs in spec.items()}
        self._arrays: dict[tuple[str, str], np.ndarray] = {}
        self._where: dict[tuple[str, str], tuple[np.ndarray, int]] = {}
        for c, vs in spec.items():
            for kind in ("Real", "Integer", "Boolean"):
                names = [v for v, t, _ in vs if t == kind]
                if names:
                    arr = np.zeros(len(names), dtype=_DTYPES[kind])
                    for i, v in enumerate(names):
                        self._where[c, v] = (arr, i)
        self.watched: list[tuple[str, str]] = []

    def variables(self, component: str):
        return self.by_name[component].variables

    def watch(self, component: str, variable: str) -> None:
        self.watched.append((component, variable))

    def watched_arrays(self, component: str, variable: str) -> tuple[np.ndarray, int]:
        return self._where[component, variable]

    def refresh_probes(self) -> None:
        pass

    def publish(self, values: dict[tuple[str, str], object]) -> None:
        for key, value in values.items():
            arr, i = self._where[key]
            arr[i] = value
