"""Measure the master's own cost per base step with zero-cost components shaped like the platform.

    python bench/overhead.py [--steps N] [--algorithm gauss-seidel|jacobi] [--coupling NAME]
                             [--record] [--guard]

Nine null components (setpoint, controller, six actuators, platform) with the connections of the
rate-control scheme; their blocks and do_step cost nothing, so the time per step is the master's
(value transfer, scheduling, observers; `--guard` adds the plausibility guard that `harness run`
always attaches, with the six limb-stroke rules). Printed: microseconds per base step and per
component.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from fmus.common.schemes import Scheme
from fmus.common.vocabulary import (
    ACTUATOR_OUTPUTS,
    ACTUATORS,
    CONTROLLER,
    LIMB_LENGTH,
    PLATFORM,
    SETPOINT,
    STATE,
    limb,
)
from harness.guards import PlausibilityGuard, StrokeRule
from harness.master import (
    ALGORITHMS,
    COUPLINGS,
    Connection,
    Execution,
    VarInfo,
    make_coupling,
    resolve_coupling,
)
from harness.recorder import CsvRecorder


class _NullBlock:
    def __init__(self, n: int, kind: str) -> None:
        self.values = np.zeros(n, dtype=np.float64 if kind == "Real" else np.int32)

    def read(self) -> None:
        pass

    def write(self) -> None:
        pass


class NullSlave:
    """A component that costs nothing: the baseline for the master's overhead."""

    def __init__(self, name: str, inputs: Sequence[str], outputs: Sequence[str], feedthrough: bool) -> None:
        self.name = name
        self.variables: dict[str, VarInfo] = {}
        for i, n in enumerate(inputs):
            self.variables[n] = VarInfo(n, i, "Real", "input", "1")
        deps = tuple(inputs) if feedthrough else ()
        for j, n in enumerate(outputs):
            self.variables[n] = VarInfo(n, len(inputs) + j, "Real", "output", "1", None, "continuous", deps)

    def block(self, type: str, names: Sequence[str]) -> _NullBlock:
        return _NullBlock(len(names), type)

    def set_value(self, name: str, value: float) -> None:
        pass

    def setup_experiment(self, start: float, stop: float | None) -> None:
        pass

    def enter_initialization_mode(self) -> None:
        pass

    def exit_initialization_mode(self) -> None:
        pass

    def do_step(self, t: float, h: float) -> None:
        pass

    def terminate(self) -> None:
        pass

    def free(self) -> None:
        pass


def platform_like() -> tuple[list[NullSlave], list[Connection]]:
    """The rate-control scheme's shape (Scheme.RATE.connections): 9 components, each with the
    inputs and outputs its connections name (the actuators and the platform with all their outputs)."""
    wiring = Scheme.RATE.connections(with_equilibrium_start=False)
    conns = [Connection(*c) for c in wiring]
    outputs: dict[str, list[str]] = {SETPOINT: [], CONTROLLER: [], PLATFORM: [*STATE]}
    outputs.update({a: list(ACTUATOR_OUTPUTS) for a in ACTUATORS})
    inputs: dict[str, list[str]] = {name: [] for name in outputs}
    for c in wiring:
        if c.src_var not in outputs[c.src]:
            outputs[c.src].append(c.src_var)
        if c.dst_var not in inputs[c.dst]:
            inputs[c.dst].append(c.dst_var)
    slaves = [NullSlave(name, inputs[name], outputs[name], name == CONTROLLER) for name in outputs]
    return slaves, conns


def measure(n_steps: int, algorithm: str, record: bool, guard: bool = False, coupling: str = "zoh") -> float:
    """Seconds per base step of the master with null components (`coupling`: one of COUPLINGS)."""
    slaves, conns = platform_like()
    ex = Execution(slaves, conns, 1e-4, 0.0,
                   ALGORITHMS[algorithm](make_coupling(resolve_coupling(coupling, algorithm))))
    if guard:
        limits = (-1.0, 1.0)
        rules = [StrokeRule(a, PLATFORM, limb(LIMB_LENGTH, k), *limits, limits)
                 for k, a in enumerate(ACTUATORS, start=1)]
        ex.add_observer(PlausibilityGuard(rules))
    with tempfile.TemporaryDirectory() as tmp:
        if record:
            outputs = [(s.name, v) for s in slaves for v, i in s.variables.items() if i.causality == "output"]
            ex.add_observer(CsvRecorder(Path(tmp) / "out.csv", outputs))
        ex.initialize()
        t0 = time.perf_counter()
        ex.run(n_steps)
        dt = time.perf_counter() - t0
        ex.terminate()
    return dt / n_steps


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--algorithm", choices=tuple(ALGORITHMS), default="gauss-seidel")
    parser.add_argument("--coupling", choices=COUPLINGS, default="zoh", help="input coupling (default zoh)")
    parser.add_argument("--record", action="store_true", help="also record every output every step")
    parser.add_argument("--guard", action="store_true", help="also run the plausibility guard")
    args = parser.parse_args(argv)
    per_step = min(measure(args.steps, args.algorithm, args.record, args.guard, args.coupling)
                   for _ in range(3))
    n = len(platform_like()[0])
    extras = ((f" {args.coupling}" if args.coupling != "zoh" else "") + (" + recorder" if args.record else "")
              + (" + guard" if args.guard else ""))
    print(
        f"{args.algorithm}{extras}: {per_step * 1e6:.1f} us per base step, "
        f"{per_step * 1e6 / n:.2f} us per component per step ({n} components)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
