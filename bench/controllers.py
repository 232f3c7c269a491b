"""Benchmark of the controller FMUs (RateController, ForceController) through fmpy.

Prints us per communication step (set all Real inputs, doStep, get all Real outputs) of each built
controller FMU beside the trivial yardstick round trip (bench/yardstick.py), the ratio in yardstick
round trips, and the cost of the pure control laws and the Setpoint in process (per evaluation: the
free functions the adapters call, the law objects, the Setpoint's step and smooth profiles).

    .venv/bin/python bench/controllers.py            # laws and FMUs
    .venv/bin/python bench/controllers.py --laws     # the in-process laws only (no FMU build)

Law figures are the best of 5 repeats in CPU time of the process; on a loaded machine compare runs
made side by side.
"""

from __future__ import annotations

import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from yardstick import build_yardstick, time_round_trips  # noqa: E402


def best_us(func, number: int, repeat: int = 5) -> float:
    """Best of `repeat` runs, us per call, in CPU time of this process (less disturbed than wall
    time when other processes share the cores; single-threaded code, so equal when idle)."""
    return min(timeit.repeat(func, number=number, repeat=repeat, timer=time.process_time)) / number * 1e6


def fmu_io(fmu: str) -> tuple[dict[str, float], list[str]]:
    """Real inputs with their start values (measured pose slightly off the desired one) and all
    Real outputs of an FMU."""
    from fmpy import read_model_description

    md = read_model_description(fmu)
    inputs = {v.name: float(v.start) for v in md.modelVariables
              if v.causality == "input" and v.type == "Real"}
    for name, offset in (("x", 0.002), ("z", -0.003), ("alpha", 0.01), ("gamma", -0.02), ("vz", 0.01)):
        if name in inputs:
            inputs[name] += offset
    outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    return inputs, outputs


def law_figures() -> dict[str, float]:
    """In-process cost (us) of the pure laws at the nominal pose with small errors, and of the
    Setpoint (step profile after the step, smooth profile mid-move)."""
    from fmus.common.kinematics import Geometry
    from fmus.common.parameters import REFERENCE
    from fmus.controllers.design.gains import DEFAULT_FORCE_GAINS, DEFAULT_RATE_GAINS
    from fmus.controllers.force_controller.force_control import (
        ConditionLimits,
        ForceControlLaw,
        ForceControlOptions,
    )
    from fmus.controllers.rate_controller.rate_control import rate_control
    from fmus.controllers.setpoint.setpoint import SMOOTH, SetpointParameters, setpoint

    geometry = Geometry.reference()
    pose_d = np.array(REFERENCE.nominal_pose, dtype=float)
    pose = pose_d + np.array([0.002, 0.0, -0.003, 0.01, 0.0, -0.02])
    twist = np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.0])
    L = np.full(6, 1.5)
    Ldot = np.zeros(6)
    law = ForceControlLaw(geometry, DEFAULT_FORCE_GAINS, ConditionLimits(), ForceControlOptions(), pose)
    F = np.full(6, 500.0)
    step, smooth = SetpointParameters(), SetpointParameters(profile=SMOOTH)
    figures = {
        "rate law, rate_control(geometry, gains, ...) (us)": best_us(
            lambda: rate_control(geometry, DEFAULT_RATE_GAINS, pose_d, np.zeros(6), L, Ldot), 5000),
    }
    try:
        from fmus.controllers.rate_controller.rate_control import RateControlLaw
    except ImportError:  # before the compiled laws
        pass
    else:
        rate = RateControlLaw(geometry, DEFAULT_RATE_GAINS)
        figures["rate law, RateControlLaw.evaluate (us)"] = best_us(
            lambda: rate.evaluate(pose_d, np.zeros(6), L, Ldot), 5000)
    figures["force law, ForceControlLaw.evaluate (us)"] = best_us(
        lambda: law.evaluate(0.0, pose_d, np.zeros(6), pose, twist, F), 5000)
    figures["setpoint, step profile (us)"] = best_us(lambda: setpoint(step, 0.2), 5000)
    figures["setpoint, smooth profile (us)"] = best_us(lambda: setpoint(smooth, 0.12), 5000)
    return figures


def main() -> int:
    figures = law_figures()
    if "--laws" in sys.argv[1:]:
        for label, value in figures.items():
            print(f"{label:58s}{value:9.1f}")
        return 0
    from buildtools.build import FMU_SOURCES, build_fmu
    from fmus.common.vocabulary import FORCE_CONTROLLER, RATE_CONTROLLER

    with tempfile.TemporaryDirectory(prefix="bench_ctrl_") as tmp:
        yard = build_yardstick(tmp)
        yard_us = time_round_trips(yard, {"u": 1.0}, ["y"], 20000, 1e-3)
        steps = {}
        for name in (RATE_CONTROLLER.name, FORCE_CONTROLLER.name):
            source = next(s for s in FMU_SOURCES if s.model_name == name)
            fmu = str(build_fmu(source, build_dir=Path(tmp)))
            inputs, outputs = fmu_io(fmu)
            steps[name] = (time_round_trips(fmu, inputs, outputs, 5000, 1e-3), len(inputs), len(outputs))
    for label, value in figures.items():
        print(f"{label:58s}{value:9.1f}")
    for name, (us, n_in, n_out) in steps.items():
        print(f"{name} step (set {n_in}, doStep, get {n_out}) (us){'':{max(0, 20 - len(name))}s}{us:9.1f}"
              f"   = {us / yard_us:5.1f} yardstick round trips")
    print(f"{'yardstick round trip (set u, doStep, get y) (us)':58s}{yard_us:9.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
