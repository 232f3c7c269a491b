"""In-process mock components implementing harness.master.Slave (no FMU, no ctypes)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from harness.errors import StepFailedError
from harness.master import VarInfo


class MockBlock:
    """A ValueBlock over a mock's value dictionary; every access is logged."""

    def __init__(
        self, slave: MockSlave, kind: str, names: Sequence[str], values: np.ndarray | None = None
    ) -> None:
        self.slave = slave
        self.names = list(names)
        if values is None:
            values = np.zeros(len(names), dtype=np.float64 if kind == "Real" else np.int32)
        self.values = values

    def read(self) -> None:
        s = self.slave
        s.refresh()
        for i, n in enumerate(self.names):
            self.values[i] = s.values[n]
        s.log.append(("get", s.name, tuple(self.names), tuple(self.values.tolist())))

    def write(self) -> None:
        s = self.slave
        for i, n in enumerate(self.names):
            s.values[n] = self.values[i].item()
        s.log.append(("set", s.name, tuple(self.names), tuple(self.values.tolist())))


class MockSlave:
    """A component defined by Python functions.

    `outputs(values, state)` returns the outputs from the current values (inputs, parameters) and
    the state; `step(values, state, t, h)` advances the state. `deps` maps each output to the inputs
    it depends on directly (None = all inputs). All components of a test share one `log` list.
    """

    def __init__(
        self,
        name: str,
        inputs: Mapping[str, float] = (),
        outputs: Mapping[str, tuple[str, ...] | None] = (),
        parameters: Mapping[str, float] = (),
        output_fn: Callable[[dict, dict], Mapping[str, float]] | None = None,
        step_fn: Callable[[dict, dict, float, float], None] | None = None,
        log: list | None = None,
        state: dict | None = None,
        fail_at: float | None = None,
    ) -> None:
        self.name = name
        self.log = log if log is not None else []
        self.state = dict(state or {})
        self.fail_at = fail_at
        self.values: dict[str, float] = {}
        variables: dict[str, VarInfo] = {}
        vr = 0
        for n, start in dict(parameters).items():
            variables[n] = VarInfo(n, vr, "Real", "parameter", "1", start, "fixed")
            self.values[n] = start
            vr += 1
        for n, start in dict(inputs).items():
            variables[n] = VarInfo(n, vr, "Real", "input", "1", start, "continuous")
            self.values[n] = start
            vr += 1
        for n, deps in dict(outputs).items():
            variables[n] = VarInfo(n, vr, "Real", "output", "1", None, "continuous", deps)
            self.values[n] = 0.0
            vr += 1
        self.variables = variables
        self.output_fn = output_fn or (lambda v, s: {})
        self.step_fn = step_fn or (lambda v, s, t, h: None)
        self.steps: list[tuple[float, float]] = []
        self.mode = "instantiated"

    def refresh(self) -> None:
        self.values.update(self.output_fn(self.values, self.state))

    def block(self, type: str, names: Sequence[str], values: np.ndarray | None = None) -> MockBlock:
        return MockBlock(self, type, names, values)

    def set_value(self, name: str, value: float) -> None:
        self.values[name] = value

    def setup_experiment(self, start: float, stop: float | None) -> None:
        self.log.append(("setup", self.name, start, stop))

    def enter_initialization_mode(self) -> None:
        self.mode = "init"
        self.log.append(("enter_init", self.name))

    def exit_initialization_mode(self) -> None:
        self.mode = "step"
        self.log.append(("exit_init", self.name))

    def do_step(self, t: float, h: float) -> None:
        if self.fail_at is not None and t + h > self.fail_at:
            raise StepFailedError(self.name, t, "mock failure", "mock log message")
        self.steps.append((t, h))
        self.log.append(("step", self.name, t, h))
        self.step_fn(self.values, self.state, t, h)

    def terminate(self) -> None:
        self.log.append(("terminate", self.name))

    def free(self) -> None:
        self.log.append(("free", self.name))


def counter(name: str, log: list, **kw) -> MockSlave:
    """Output y = number of steps taken so far (no inputs, no feed-through)."""

    def step(v: dict, s: dict, t: float, h: float) -> None:
        s["n"] += 1

    return MockSlave(
        name,
        outputs={"y": ()},
        output_fn=lambda v, s: {"y": float(s["n"])},
        step_fn=step,
        state={"n": 0},
        log=log,
        **kw,
    )


def gain(name: str, log: list, k: float = 2.0, **kw) -> MockSlave:
    """y = k * u, direct feed-through."""
    return MockSlave(
        name,
        inputs={"u": 0.0},
        outputs={"y": ("u",)},
        parameters={"k": k},
        output_fn=lambda v, s: {"y": v["k"] * v["u"]},
        log=log,
        **kw,
    )


def holder(name: str, log: list, **kw) -> MockSlave:
    """y = the input u seen at the last step (a unit delay, no feed-through)."""

    def step(v: dict, s: dict, t: float, h: float) -> None:
        s["x"] = v["u"]

    return MockSlave(
        name,
        inputs={"u": 0.0},
        outputs={"y": ()},
        output_fn=lambda v, s: {"y": s["x"]},
        step_fn=step,
        state={"x": 0.0},
        log=log,
        **kw,
    )


class Probe:
    """Observer recording the published values of some variables at every sample."""

    def __init__(self, variables: Sequence[tuple[str, str]]) -> None:
        self.variables = list(variables)
        self.samples: list[tuple[int, float, tuple[float, ...]]] = []
        self.finished = False

    def attach(self, execution) -> None:
        self.ex = execution
        for c, v in self.variables:
            execution.watch(c, v)

    def sample(self, k: int, t: float) -> None:
        vals = []
        for c, v in self.variables:
            arr, i = self.ex.watched_arrays(c, v)
            vals.append(float(arr[i]))
        self.samples.append((k, t, tuple(vals)))

    def finish(self) -> None:
        self.finished = True
