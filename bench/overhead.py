"""Measure the master's own cost per base step with zero-cost components shaped like the platform.

    python bench/overhead.py [--steps N] [--algorithm gauss-seidel|jacobi] [--record] [--guard]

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

from harness.guards import PlausibilityGuard, StrokeRule
from harness.master import ALGORITHMS, Connection, Execution, VarInfo
from harness.recorder import CsvRecorder

POSE = ("x", "y", "z", "alpha", "beta", "gamma")
TWIST = ("vx", "vy", "vz", "wx", "wy", "wz")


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
    """The rate-control scheme's shape: 9 components, 108 connections."""
    sp_out = [f"{a}_d" for a in (*POSE, *TWIST)]
    limbs = [f"L[{i}]" for i in range(1, 7)] + [f"Ldot[{i}]" for i in range(1, 7)]
    pf_out = [*POSE, *TWIST, *limbs]
    ctrl_in = [*sp_out, *(f"{a}_m" for a in (*POSE, *TWIST))]
    slaves = [
        NullSlave("setpoint", [], sp_out, False),
        NullSlave("controller", ctrl_in, [f"i[{i}]" for i in range(1, 7)], True),
    ]
    act_out = ["F", "F_meas", "p1", "p2", "xs", "Q1", "Q2"]
    slaves += [NullSlave(f"actuator{i}", ["i", "xs_cmd", "L", "Ldot"], act_out, False) for i in range(1, 7)]
    slaves.append(NullSlave("platform", [f"F[{i}]" for i in range(1, 7)], pf_out, False))
    conns = [Connection("setpoint", n, "controller", n) for n in sp_out]
    conns += [Connection("platform", a, "controller", f"{a}_m") for a in (*POSE, *TWIST)]
    for i in range(1, 7):
        conns += [
            Connection("controller", f"i[{i}]", f"actuator{i}", "i"),
            Connection("platform", f"L[{i}]", f"actuator{i}", "L"),
            Connection("platform", f"Ldot[{i}]", f"actuator{i}", "Ldot"),
            Connection(f"actuator{i}", "F", "platform", f"F[{i}]"),
        ]
    return slaves, conns


def measure(n_steps: int, algorithm: str, record: bool, guard: bool = False) -> float:
    """Seconds per base step of the master with null components."""
    slaves, conns = platform_like()
    ex = Execution(slaves, conns, 1e-4, 0.0, ALGORITHMS[algorithm]())
    if guard:
        limits = (-1.0, 1.0)
        rules = [StrokeRule(f"actuator{i}", "platform", f"L[{i}]", *limits, limits) for i in range(1, 7)]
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
    parser.add_argument("--record", action="store_true", help="also record every output every step")
    parser.add_argument("--guard", action="store_true", help="also run the plausibility guard")
    args = parser.parse_args(argv)
    per_step = min(measure(args.steps, args.algorithm, args.record, args.guard) for _ in range(3))
    n = len(platform_like()[0])
    extras = (" + recorder" if args.record else "") + (" + guard" if args.guard else "")
    print(
        f"{args.algorithm}{extras}: {per_step * 1e6:.1f} us per base step, "
        f"{per_step * 1e6 / n:.2f} us per component per step ({n} components)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
