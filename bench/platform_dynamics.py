"""Benchmark of PlatformDynamics, numba kernels and numpy reference side by side.

Prints, for both paths (numba kernels of fmus/platform_dynamics/kernels.py and the numpy reference):
microseconds per dynamics evaluation (ODE right-hand side), per RK4 step, per 1e-3 s communication
step of the built FMU under fmpy (set F[1..6], doStep, get the 24 outputs, default internal step
h_internal = 1e-3 s, i.e. 4 evaluations), the trivial yardstick round trip (bench/yardstick.py) and
the ratio in yardstick round trips (target <= 30). Then the start-up cost of the FMU (instantiate,
initialise, first doStep) with numpy, with numba and an empty compilation cache (cold: JIT compile)
and with numba and a warm cache (a fresh extraction of the FMU, as every run gets).

Every FMU measurement runs in a fresh interpreter (STEWART_NO_NUMBA=1 for the numpy path), so the
FMU imports its bundled `fmus` package exactly as under a master.

    .venv/bin/python bench/platform_dynamics.py [--no-startup]
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

BENCH_DIR = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH_DIR))

from yardstick import build_yardstick, time_round_trips  # noqa: E402

from fmus.common.vocabulary import LIMB_FORCE, PLATFORM_LIMB_OUTPUTS, STATE, limb_names  # noqa: E402

TARGET_ROUND_TRIPS = 30
OUTPUTS = [*STATE, *(n for var in PLATFORM_LIMB_OUTPUTS for n in limb_names(var))]


def best_us(func, number: int, repeat: int = 5) -> float:
    return min(timeit.repeat(func, number=number, repeat=repeat)) / number * 1e6


def _holding_inputs() -> dict[str, float]:
    from fmus.common.kinematics import Geometry
    from fmus.common.parameters import REFERENCE
    from fmus.platform_dynamics.rigid_body import holding_forces

    forces = holding_forces(Geometry.reference(), REFERENCE, np.array(REFERENCE.nominal_pose))
    return {n: float(f) for n, f in zip(limb_names(LIMB_FORCE), forces, strict=True)}


# ------------------------------------------------------------------ child modes (fresh interpreter)
def child_round_trips(fmu: str, yardstick: str, inputs: dict[str, float]) -> dict[str, float]:
    """us per communication step of `fmu` and per yardstick round trip, in this process."""
    step_us = time_round_trips(fmu, inputs, OUTPUTS, 5000, 1e-3)
    yard_us = time_round_trips(yardstick, {"u": 1.0}, ["y"], 20000, 1e-3)
    return {"step_us": step_us, "yard_us": yard_us}


def child_startup(fmu: str, inputs: dict[str, float]) -> dict[str, float]:
    """Seconds from FMU2Slave() to the end of the first doStep (fresh extraction, like a run)."""
    import shutil

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(fmu)
    refs = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(fmu)
    try:
        start = time.perf_counter()
        slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName="startup")
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        initialised = time.perf_counter()
        slave.setReal([refs[k] for k in inputs], list(inputs.values()))
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
        first_step = time.perf_counter()
        slave.terminate()
        slave.freeInstance()
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)
    return {"init_s": initialised - start, "first_step_s": first_step - initialised,
            "total_s": first_step - start, "fmus_package": sys.modules["fmus"].__file__}


def run_child(mode: str, env: dict[str, str], *args: str) -> dict[str, float]:
    """Run this script in `mode` in a fresh interpreter; return its JSON answer."""
    out = subprocess.run([sys.executable, __file__, mode, *args], env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"bench child {mode} failed ({out.returncode}):\n{out.stdout}\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


# ------------------------------------------------------------------ main
def model_figures() -> dict[str, dict[str, float]]:
    """In-process us per evaluation / RK4 step for both backends."""
    from fmus.common.kinematics import Geometry
    from fmus.common.parameters import REFERENCE
    from fmus.platform_dynamics import kernels
    from fmus.platform_dynamics.rigid_body import RigidBodyModel, RigidBodyParameters
    from fmus.platform_dynamics.table import H_INTERNAL

    geometry = Geometry.reference()
    params = RigidBodyParameters.from_platform(REFERENCE)
    numpy_model = RigidBodyModel(geometry, params, backend="numpy")
    pose = np.array(REFERENCE.nominal_pose) + np.array([0.01, -0.02, 0.03, 0.02, -0.01, 0.05])
    twist = np.array([0.1, -0.2, 0.3, 0.4, -0.5, 0.6])
    forces = numpy_model.holding_forces(np.array(REFERENCE.nominal_pose))
    y = np.concatenate([pose, twist])
    figures = {"numpy": {
        "eval_us": best_us(lambda: numpy_model.ode_rhs(y, forces), 5000),
        "advance_us": best_us(lambda: numpy_model.advance(y, forces, H_INTERNAL, 1), 2000),
    }}
    if kernels.AVAILABLE:
        model = RigidBodyModel(geometry, params, backend="numba")
        out = np.empty(12)
        start = time.perf_counter()
        model.advance(y, forces, H_INTERNAL, 1)  # compiles (or loads from the cache)
        first = time.perf_counter() - start
        kernels.rhs(y, forces, np.zeros(6), model.packed, out)
        ten = best_us(lambda: model.advance(y, forces, H_INTERNAL / 10, 10), 5000)
        figures["numba"] = {
            "eval_us": best_us(lambda: kernels.rhs(y, forces, np.zeros(6), model.packed, out), 20000),
            "eval_in_loop_us": ten / 40.0,
            "advance_us": best_us(lambda: model.advance(y, forces, H_INTERNAL, 1), 20000),
            "first_call_s": first,
        }
    return figures


def main(startup: bool = True) -> int:
    from buildtools.build import FMU_SOURCES, build_fmu
    from fmus.platform_dynamics import kernels

    figures = model_figures()
    inputs = _holding_inputs()
    env = dict(os.environ)
    env_numpy = {**env, "STEWART_NO_NUMBA": "1"}
    with tempfile.TemporaryDirectory(prefix="bench_pd_") as tmp:
        source = next(s for s in FMU_SOURCES if s.model_name == "PlatformDynamics")
        fmu = str(build_fmu(source, build_dir=Path(tmp)))
        yard = str(build_yardstick(tmp))
        arg = json.dumps(inputs)
        paths = {"numpy": env_numpy}
        if kernels.AVAILABLE:
            # warm the persistent cache first, so the step figure is not a compile
            run_child("--startup", env, fmu, arg)
            paths["numba"] = env
        for name, child_env in paths.items():
            figures[name].update(run_child("--round-trips", child_env, fmu, yard, arg))
        if startup:
            figures["numpy"]["startup"] = run_child("--startup", env_numpy, fmu, arg)
            if kernels.AVAILABLE:
                cache = Path(tmp) / "numba_cache"
                cold_env = {**env, "NUMBA_CACHE_DIR": str(cache)}
                figures["numba"]["startup_cold"] = run_child("--startup", cold_env, fmu, arg)
                figures["numba"]["startup_warm"] = run_child("--startup", cold_env, fmu, arg)

    print(f"{'':52s}{'numba':>10s}{'numpy':>10s}")

    def row(label: str, key: str, fmt: str = "10.2f") -> None:
        cells = [format(figures[p][key], fmt) if p in figures and key in figures[p] else f"{'-':>10s}"
                 for p in ("numba", "numpy")]
        print(f"{label:52s}{cells[0]}{cells[1]}")

    row("ODE right-hand side, one evaluation (us)", "eval_us")
    row("  per evaluation inside the RK4 loop (us)", "eval_in_loop_us")
    row("one RK4 step (4 evaluations) + limb outputs (us)", "advance_us")
    row("FMU communication step 1e-3 s (set 6, doStep, get 24) (us)", "step_us")
    row("yardstick round trip (set u, doStep, get y) (us)", "yard_us")
    for p in figures:
        figures[p]["ratio"] = figures[p]["step_us"] / figures[p]["yard_us"]
    row(f"PlatformDynamics step in yardstick round trips (target <= {TARGET_ROUND_TRIPS})", "ratio", "10.1f")
    if "numba" in figures:
        print(f"first advance() call in this process (compile or cache load): "
              f"{figures['numba']['first_call_s']:.2f} s")
    if startup:
        print("FMU start-up, instantiate + initialise + first doStep (s):")
        rows = [("numpy (STEWART_NO_NUMBA=1)", figures["numpy"]["startup"])]
        if "numba" in figures:
            rows += [("numba, empty cache (JIT compile)", figures["numba"]["startup_cold"]),
                     ("numba, warm cache (new extraction)", figures["numba"]["startup_warm"])]
        for label, s in rows:
            print(f"  {label:38s} init {s['init_s']:6.2f}  first doStep {s['first_step_s']:6.2f}  "
                  f"total {s['total_s']:6.2f}")
    return 0


if __name__ == "__main__":
    # children leave with os._exit: pythonfmu 0.7's library destructor (finalizePythonInterpreter)
    # reads freed memory at process exit, which aborts the process now and then once numba is used
    # inside an FMU ("corrupted double-linked list"); the figures are printed before that
    if len(sys.argv) > 1 and sys.argv[1] == "--round-trips":
        print(json.dumps(child_round_trips(sys.argv[2], sys.argv[3], json.loads(sys.argv[4]))), flush=True)
        os._exit(0)
    elif len(sys.argv) > 1 and sys.argv[1] == "--startup":
        print(json.dumps(child_startup(sys.argv[2], json.loads(sys.argv[3]))), flush=True)
        os._exit(0)
    else:
        sys.exit(main(startup="--no-startup" not in sys.argv))
