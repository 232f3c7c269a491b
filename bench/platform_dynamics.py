"""Benchmark of PlatformDynamics: one dynamics evaluation, one RK4 step, one FMU communication step.

Prints microseconds per dynamics evaluation (pure model), per 1e-3 s communication step of the built
FMU under fmpy (set F[1..6], doStep, get the 24 outputs) with the default internal step, and the
same round trip of the trivial yardstick FMU (bench/yardstick.py). Target: <= 30 yardstick round
trips per communication step.

    .venv/bin/python bench/platform_dynamics.py
"""

from __future__ import annotations

import sys
import tempfile
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from yardstick import build_yardstick, time_round_trips  # noqa: E402

from fmus.common.kinematics import Geometry  # noqa: E402
from fmus.common.parameters import REFERENCE  # noqa: E402
from fmus.platform_dynamics.rigid_body import RigidBodyModel, RigidBodyParameters  # noqa: E402
from fmus.platform_dynamics.table import H_INTERNAL, LENGTH_OUTPUTS, RATE_OUTPUTS  # noqa: E402

TARGET_ROUND_TRIPS = 30


def best_us(func, number: int, repeat: int = 5) -> float:
    return min(timeit.repeat(func, number=number, repeat=repeat)) / number * 1e6


def main() -> int:
    from harness.build import FMU_SOURCES, build_fmu

    geometry = Geometry.reference()
    model = RigidBodyModel(geometry, RigidBodyParameters.from_platform(REFERENCE))
    pose = np.array(REFERENCE.nominal_pose) + np.array([0.01, -0.02, 0.03, 0.02, -0.01, 0.05])
    twist = np.array([0.1, -0.2, 0.3, 0.4, -0.5, 0.6])
    forces = model.holding_forces(np.array(REFERENCE.nominal_pose))
    y = np.concatenate([pose, twist])
    eval_us = best_us(lambda: model.accelerations(pose, twist, forces), 5000)
    rhs_us = best_us(lambda: model.ode_rhs(y, forces), 5000)
    rk4_us = best_us(lambda: model.rk4_step(y, forces, H_INTERNAL), 2000)

    outputs = ["x", "y", "z", "alpha", "beta", "gamma", "vx", "vy", "vz", "wx", "wy", "wz",
               *LENGTH_OUTPUTS, *RATE_OUTPUTS]
    n = 5000
    with tempfile.TemporaryDirectory(prefix="bench_pd_") as tmp:
        source = next(s for s in FMU_SOURCES if s.model_name == "PlatformDynamics")
        fmu = build_fmu(source, build_dir=Path(tmp))
        inputs = {f"F[{i + 1}]": float(f) for i, f in enumerate(forces)}
        step_us = time_round_trips(fmu, inputs, outputs, n, 1e-3)
        yard_us = time_round_trips(build_yardstick(tmp), {"u": 1.0}, ["y"], 20000, 1e-3)
    ratio = step_us / yard_us
    print(f"dynamics evaluation [a; alpha] (6x6 assembly + solve): {eval_us:8.1f} us")
    print(f"ODE right-hand side (+ Euler rates):                   {rhs_us:8.1f} us")
    print(f"one RK4 step (4 right-hand sides):                     {rk4_us:8.1f} us")
    print(f"FMU communication step h=1e-3 s, h_internal={H_INTERNAL:g} s "
          f"(set 6, doStep, get 24): {step_us:8.1f} us")
    print(f"yardstick round trip (set u, doStep, get y):           {yard_us:8.1f} us")
    print(f"PlatformDynamics step = {ratio:.1f} yardstick round trips (target <= {TARGET_ROUND_TRIPS})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
