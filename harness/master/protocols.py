"""What the master talks to and the protocols between its parts.

* components: `Slave`, its `ValueBlock`s and `VarInfo`s, the `Connection`s between them. The master
  never touches ctypes or FMI: a component is anything implementing `Slave` (`harness.fmu.FmuSlave`
  over fmpy, or a test mock);
* the step: an `Algorithm` (`harness.master.algorithms`) owns the `Transfer`
  (`harness.master.transfer`) and is driven by the execution through `connect(transfer)`,
  `setup(clock)` and `step(k)` (`AlgorithmProtocol`); it moves values with the pulls of its coupling;
* the pull protocol: a `Coupling` is bound once (`bind(transfer, schedule)`) and gives `Pulls`:
  `pull_of(component)`, a call without arguments that sets the component's connected inputs (and
  then its overrides) and writes them, and `commence(k)` (or None), called once at the start of
  base step k before the first pull of that step;
* the outside: an `Observer` sees an `ObservedExecution`, a read-only view; a `Manipulator` sees a
  `ManipulatedExecution` (time and input overrides).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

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

    # for the adaptive master only (`harness.master.adaptive`): `save_state()` (the component's
    # state into its one slot, fmi2GetFMUstate) and `restore_state()` (back to it, fmi2SetFMUstate)


@dataclass(frozen=True)
class Connection:
    """`src.src_var` (an output) feeds `dst.dst_var` (an input)."""

    src: str
    src_var: str
    dst: str
    dst_var: str

    def __str__(self) -> str:
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}"


class Clock(Protocol):
    """The time of an execution: t_k = start_time + k * step_size (integer counter k)."""

    start_time: float
    step_size: float


class Schedule(Protocol):
    """What a coupling needs to know of the algorithm that steps the components."""

    order: list[str]

    def sees_stepped(self, source: str, destination: str) -> bool:
        """True when, during a base step, `source` has already published its step-end outputs
        by the time `destination` pulls (Gauss-Seidel: `source` is earlier in the order)."""
        ...


class CouplingMemory(Protocol):
    """The history a coupling keeps between steps, for a master that rolls steps back or changes
    the step (`harness.master.adaptive`): `rows` y_k, y_{k-1}, ... of the coupled Real outputs
    (newest first; column j is the joint Real output `index[j]`, `Transfer.joint`), `filled` the
    rows holding values (settable), `rearm()`: the next `commence(k)` snapshots the published
    values whatever k (a macro step restarting its counter at 0), `save()` / `restore(saved)`:
    the rows and counters."""

    rows: np.ndarray
    index: np.ndarray
    filled: int

    def rearm(self) -> None: ...

    def save(self) -> Any: ...

    def restore(self, saved: Any) -> None: ...


class Pulls(Protocol):
    """A coupling bound to a transfer (`Coupling.bind`): the pull protocol of the algorithms.

    `pull_of(component)` is made once per component at set-up and called at every step the
    component takes; `commence(k)`, when not None, is called once at the start of base step k (every
    published value is still the one of t_k), before the first pull of that step; `memory`: the
    coupling's history (`CouplingMemory`), None for a coupling without one (the zero-order hold)."""

    commence: Callable[[int], None] | None
    memory: CouplingMemory | None

    def pull_of(self, component: str) -> Callable[[], None]: ...


@dataclass(frozen=True)
class BoundPulls:
    """`Pulls` as a record: `pull_of`, `commence` (None: nothing to do at a step's start) and
    `memory` (None: no history)."""

    pull_of: Callable[[str], Callable[[], None]]
    commence: Callable[[int], None] | None = field(default=None)
    memory: CouplingMemory | None = field(default=None)


class ObservedExecution(Protocol):
    """What an observer sees: the time, the components' variables, the watched values (read-only
    arrays updated in place), the published outputs; `watch` only in `attach`."""

    start_time: float
    step_size: float

    def variables(self, component: str) -> Mapping[str, VarInfo]: ...

    def watch(self, component: str, variable: str) -> None: ...

    def watched_arrays(self, component: str, variable: str) -> tuple[np.ndarray, int]: ...

    def refresh_probes(self) -> None: ...

    def joint(self, kind: str = "Real") -> np.ndarray: ...

    def joint_index(self, component: str, variable: str) -> int: ...

    def output_type(self, component: str, variable: str) -> str: ...

    def published(self, component: str, variable: str) -> float: ...

    def source_of(self, component: str, variable: str) -> Connection | None: ...

    def nonfinite_culprit(self) -> tuple[str, list[str]] | None: ...


class ManipulatedExecution(Protocol):
    """What a manipulator sees: the time and the overrides of inputs."""

    start_time: float
    step_size: float

    def override(self, component: str, variable: str, value: float) -> None: ...

    def release(self, component: str, variable: str) -> None: ...


class AlgorithmProtocol(Protocol):
    """The step API the execution drives (`harness.master.algorithms.Algorithm`), in this order:

    1. `connect(transfer)` (when the execution is made): the algorithm owns the transfer;
    2. `setup(clock)` (in `Execution.initialize`, after the transfer's `build`): `order` is
       computed, the coupling bound (`Coupling.bind(transfer, self)`) and the per-step plan made;
    3. `step(k)` for k = 0, 1, ...: advance every due component from t_k to t_{k+1} (pull, do_step,
       publish through the transfer), ending with the feed-through resolution.

    For a master that varies the step (`harness.master.adaptive`): `pulls` (after `setup`) is the
    bound coupling, its `memory` the history to save, restore and resample; `set_step(start, h)`
    makes the next `step(k)` calls advance from start + k*h over h.
    """

    order: list[str]
    transfer: Any  # harness.master.transfer.Transfer
    pulls: Pulls

    def set_step(self, start: float, h: float) -> None: ...

    def connect(self, transfer: Any) -> None: ...

    def setup(self, clock: Clock) -> None: ...

    def step(self, k: int) -> None: ...


class Observer(Protocol):
    """Read-only: may call `watch` in `attach`, never sets values."""

    def attach(self, execution: ObservedExecution) -> None: ...

    def sample(self, k: int, t: float) -> None:
        """Called at every communication point k (t = t0 + k*h) once its outputs are published."""

    def finish(self) -> None: ...


class Manipulator(Protocol):
    """Scenario events: may call `override` / `release`."""

    def attach(self, execution: ManipulatedExecution) -> None: ...

    def step_commencing(self, k: int, t: float) -> None:
        """Called before the inputs of communication point k are set."""
