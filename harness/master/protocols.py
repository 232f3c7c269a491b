"""What the master talks to: components (`Slave`, its `ValueBlock`s and `VarInfo`s), the
`Connection`s between them, and the `Observer` and `Manipulator` protocols.

The master never touches ctypes or FMI: a component is anything implementing `Slave`
(`harness.fmu.FmuSlave` over fmpy, or a test mock).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    from harness.master.execution import Execution

#: The variable types the master transfers and observes.
NUMERIC = ("Real", "Integer", "Boolean")


@dataclass(frozen=True)
class VarInfo:
    """A component variable. `depends_on` (outputs): inputs it depends on directly; None = all."""

    name: str
    vr: int
    type: str
    causality: str
    unit: str | None = None
    start: float | int | bool | str | None = None
    variability: str | None = None
    depends_on: tuple[str, ...] | None = ()


class ValueBlock(Protocol):
    """A fixed set of variables of one type of one component, with a preallocated value array."""

    values: np.ndarray

    def read(self) -> None:
        """Component -> `values`."""

    def write(self) -> None:
        """`values` -> component."""


class Slave(Protocol):
    """What the master needs from a component (an FMU instance or a mock)."""

    name: str
    variables: Mapping[str, VarInfo]

    def block(self, type: str, names: Sequence[str], values: np.ndarray | None = None) -> ValueBlock:
        """A block of `names`; with `values` (a C-contiguous array of their length, float64 for Real,
        int32 otherwise) the block's `values` must be that very array (the master passes views into
        its joint output buffer). A component whose `block` takes no `values` still works: the
        master then copies its outputs into the joint buffer after each read."""
        ...

    def set_value(self, name: str, value: float | int | bool | str) -> None: ...

    def setup_experiment(self, start: float, stop: float | None) -> None: ...

    def enter_initialization_mode(self) -> None: ...

    def exit_initialization_mode(self) -> None: ...

    def do_step(self, t: float, h: float) -> None:
        """Advance from t over h; raise `StepFailedError` on any non-OK status."""

    def terminate(self) -> None: ...

    def free(self) -> None: ...


@dataclass(frozen=True)
class Connection:
    """`src.src_var` (an output) feeds `dst.dst_var` (an input)."""

    src: str
    src_var: str
    dst: str
    dst_var: str

    def __str__(self) -> str:
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}"


class Observer(Protocol):
    """Read-only: may call `Execution.watch` in `attach`, never sets values."""

    def attach(self, execution: Execution) -> None: ...

    def sample(self, k: int, t: float) -> None:
        """Called at every communication point k (t = t0 + k*h) once its outputs are published."""

    def finish(self) -> None: ...


class Manipulator(Protocol):
    """Scenario events: may call `Execution.override` / `release`."""

    def attach(self, execution: Execution) -> None: ...

    def step_commencing(self, k: int, t: float) -> None:
        """Called before the inputs of communication point k are set."""
