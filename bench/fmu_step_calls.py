"""FMU-side cost of one communication step per FMU type: us per fmi2SetReal / fmi2DoStep / fmi2GetReal.

    .venv/bin/python bench/fmu_step_calls.py [--fmus build/fmus] [--steps 5000] [--h 1e-4]
    .venv/bin/python bench/fmu_step_calls.py --vs OLD/build/fmus build/fmus   # A/B, interleaved

Per FMU, one instance is driven as the master drives it (`harness.fmu.FmuSlave`: set-up, one set of
every Real input, initialisation, then per step: set all Real inputs, doStep, get all Real outputs),
the inputs at their start values. Each call kind is timed over `--steps` steps (best of `--repeat`
loops). The whole call as the master pays it: the ctypes call, the export library's bridge into
Python (fmus/export/fmi2_python.c), the slave's plumbing (fmus/common/slave.py), the adapter and
the model. The model's own cost per call (this checkout's code: the law, kernel or `advance` the
doStep calls) is printed beside, and doStep minus it, the plumbing. With `--vs A B` the two FMU
folders are measured alternately in the same process `--rounds` times, and min and median per call
are printed side by side.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from fmus.common.vocabulary import LIMB_FORCE, LIMB_LENGTH, LIMB_RATE, MEASURED_FORCE

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from harness.fmu import FmuSlave, read_model  # noqa: E402
from harness.ssp import safe_extract  # noqa: E402


def model_costs(h: float, number: int = 3000) -> dict[str, float]:
    """Microseconds per call of each FMU's model alone (this checkout's code, the FMU's start values):
    the part of a doStep that is not plumbing (Setpoint: `setpoint`; the controllers: the law's
    `evaluate`; HydraulicActuator: the compiled `advance_kernel`; PlatformDynamics: `model.advance`)."""
    import timeit

    import numpy as np

    from fmus.common.vocabulary import limb_names
    from fmus.controllers.force_controller.force_controller_fmu import ForceController
    from fmus.controllers.rate_controller.rate_controller_fmu import RateController
    from fmus.controllers.setpoint.setpoint import setpoint
    from fmus.controllers.setpoint.setpoint_fmu import Setpoint
    from fmus.hydraulics import actuator
    from fmus.hydraulics.hydraulic_actuator_fmu import HydraulicActuator
    from fmus.hydraulics.kernel import advance_kernel
    from fmus.platform_dynamics.platform_dynamics_fmu import PlatformDynamics

    def ready(cls):
        slave = cls(instance_name="bench", resources=".")
        slave.setup_experiment(0.0, None, None)
        slave.enter_initialization_mode()
        slave.exit_initialization_mode()
        slave.do_step(0.0, h)
        return slave

    def best(fn) -> float:
        return min(timeit.repeat(fn, number=number, repeat=5)) / number * 1e6

    sp, fc, rc, ha, pd = (ready(c) for c in (Setpoint, ForceController, RateController, HydraulicActuator,
                                             PlatformDynamics))
    v = fc.values
    fc_in = [np.array([v[n] for n in group], dtype=float) for group in fc_inputs()]
    v = rc.values
    rc_in = [np.array([v[n] for n in group], dtype=float) for group in rc_inputs()]
    st, P = ha.stepper, ha.stepper.params
    n, hs, (a, b, c, d) = st._step_plan(h)
    p1, p2, xs, vs = ha.state_values
    k_args = (p1, p2, xs, vs, 0.0, ha.values["L"], 0.0, n, hs, actuator._GAMMA, float(P.x_max), st._servo,
              a, b, c, d, st._constants)
    forces = np.array([pd.values[n] for n in limb_names(LIMB_FORCE)])
    return {
        "Setpoint": best(lambda: setpoint(sp.params, 0.2)),
        "ForceController": best(lambda: fc.law.evaluate(0.0, *fc_in, sample=True)),
        "RateController": best(lambda: rc.law.evaluate(*rc_in)),
        "HydraulicActuator": best(lambda: advance_kernel(*k_args)),
        "PlatformDynamics": best(lambda: pd.model.advance(pd.y, forces, h, 1, np.zeros(6))),
    }


def fc_inputs() -> tuple[tuple[str, ...], ...]:
    from fmus.common.variables import names
    from fmus.common.vocabulary import COMMANDED_WRENCH, DESIRED_POSE, DESIRED_TWIST, POSE, TWIST

    return (DESIRED_POSE, DESIRED_TWIST, POSE, TWIST, names(MEASURED_FORCE, 6), names(LIMB_LENGTH, 6),
            names(LIMB_RATE, 6), COMMANDED_WRENCH)


def rc_inputs() -> tuple[tuple[str, ...], ...]:
    from fmus.common.variables import names
    from fmus.common.vocabulary import DESIRED_POSE, DESIRED_TWIST

    return DESIRED_POSE, DESIRED_TWIST, names(LIMB_LENGTH, 6), names(LIMB_RATE, 6)


FMUS = ("Setpoint", "ForceController", "RateController", "HydraulicActuator", "PlatformDynamics")


class Driven:
    """One initialised instance of an FMU and its per-step calls."""

    def __init__(self, fmu_path: Path, workdir: Path, h: float) -> None:
        unzip = safe_extract(fmu_path, workdir)
        model = read_model(unzip, fmu_path.name)
        self.slave = FmuSlave(f"{fmu_path.stem}_{workdir.name}", unzip, model)
        reals = [v for v in model.variables.values() if v.type == "Real"]
        outs = [v.name for v in reals if v.causality == "output"]
        ins = [v.name for v in reals if v.causality == "input"]
        self.slave.setup_experiment(0.0, None)
        self.slave.enter_initialization_mode()
        self.out_block = self.slave.block("Real", outs)
        self.in_block = self.slave.block("Real", ins) if ins else None
        self.out_block.read()
        if self.in_block is not None:
            for i, name in enumerate(ins):
                self.in_block.values[i] = self.slave.get_value(name)
            self.in_block.write()
        self.slave.exit_initialization_mode()
        self.h = h
        self.t = 0.0

    def do_step(self) -> None:
        self.slave.do_step(self.t, self.h)
        self.t += self.h

    def timings(self, steps: int, repeat: int) -> dict[str, float]:
        """Best-of-`repeat` microseconds per set, doStep, get."""
        calls = {"set": self.in_block.write if self.in_block else None, "doStep": self.do_step,
                 "get": self.out_block.read}
        out = {}
        for kind, fn in calls.items():
            if fn is None:
                out[kind] = 0.0
                continue
            best = float("inf")
            for _ in range(repeat):
                t0 = time.perf_counter()
                for _ in range(steps):
                    fn()
                best = min(best, time.perf_counter() - t0)
            out[kind] = best / steps * 1e6
        out["step"] = out["set"] + out["doStep"] + out["get"]
        return out

    def close(self) -> None:
        self.slave.terminate()
        self.slave.free()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmus", type=Path, default=REPO / "build" / "fmus")
    ap.add_argument("--vs", type=Path, nargs=2, metavar=("OLD", "NEW"), help="two FMU folders, A/B")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--h", type=float, default=1e-4)
    args = ap.parse_args(argv)
    folders = list(args.vs) if args.vs else [args.fmus]
    with tempfile.TemporaryDirectory(prefix="fmu_step_calls_") as tmp:
        driven = {(k, name): Driven(folder / f"{name}.fmu", Path(tmp) / f"{k}_{name}", args.h)
                  for k, folder in enumerate(folders) for name in FMUS if (folder / f"{name}.fmu").exists()}
        samples: dict[tuple[int, str], list[dict[str, float]]] = {key: [] for key in driven}
        for _ in range(args.rounds if args.vs else 1):
            for key, d in driven.items():
                samples[key].append(d.timings(args.steps, args.repeat))
        for d in driven.values():
            d.close()
    labels = [str(f) for f in folders]
    n = len(next(iter(samples.values())))
    print(f"us per call, {args.steps} steps of h = {args.h:g} s; min / median of {n}")
    for i, label in enumerate(labels):
        print(f"  [{i}] {label}")
    models = model_costs(args.h)
    header = f"{'FMU':<18} {'ab':>2} " + " ".join(f"{k:>15}" for k in ("set", "doStep", "get", "step"))
    print(header + f" {'model':>7} {'doStep-model':>13}")
    for name in FMUS:
        for k in range(len(folders)):
            rows = samples.get((k, name))
            if not rows:
                continue
            cells = []
            for kind in ("set", "doStep", "get", "step"):
                vals = [r[kind] for r in rows]
                cells.append(f"{min(vals):7.2f}/{statistics.median(vals):7.2f}")
            plumbing = min(r["doStep"] for r in rows) - models[name]
            print(f"{name:<18} {k:>2} " + " ".join(cells) + f" {models[name]:7.2f} {plumbing:13.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
