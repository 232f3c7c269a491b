"""HydraulicActuator benchmark: cost of one communication step beside the trivial-FMU yardstick,
and the accuracy of the internal integrator (ROS2 on h_sub sub-steps) against a tight Radau solve.

    .venv/bin/python bench/hydraulics.py

Target: at h = 1e-3 s one step (set inputs, doStep, get outputs) costs at most 10 yardstick
round trips.
"""

from __future__ import annotations

import math
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from scipy.integrate import solve_ivp  # noqa: E402
from yardstick import build_yardstick, time_round_trips  # noqa: E402

from buildtools.build import FMU_SOURCES, build_fmu  # noqa: E402
from fmus.common.vocabulary import ACTUATOR_OUTPUTS  # noqa: E402
from fmus.hydraulics.actuator import (  # noqa: E402
    ActuatorInputs,
    ActuatorParams,
    ActuatorState,
    ActuatorStepper,
    derivatives,
    initial_state,
)

OUTPUTS = list(ACTUATOR_OUTPUTS)
TARGET_ROUND_TRIPS = 10.0


def cost_table(n: int = 5000) -> bool:
    """Print the per-step cost; return True if the h = 1e-3 s target is met for both valves."""
    ok = True
    with tempfile.TemporaryDirectory(prefix="bench_hyd_") as tmp:
        yard = build_yardstick(tmp)
        source = next(s for s in FMU_SOURCES if s.model_name == "HydraulicActuator")
        fmu = build_fmu(source, Path(tmp))
        y_us = time_round_trips(yard, {"u": 1.0}, ["y"], 4 * n, 1e-3)
        print(f"yardstick round trip: {y_us:6.2f} us")
        print("valve          h [s]   sub-steps  us/step  yardstick trips")
        for valve_type, cmd_name, amp in ((1, "i", 0.01), (2, "xs_cmd", 3.0e-4)):
            for h in (1e-4, 1e-3):

                def vary(k: int, h=h, cmd_name=cmd_name, amp=amp) -> dict[str, float]:
                    t = k * h
                    return {
                        cmd_name: amp * math.sin(2 * math.pi * 5 * t),
                        "L": 1.4 + 0.01 * math.sin(6 * t),
                        "Ldot": 0.06 * math.cos(6 * t),
                    }

                us = time_round_trips(
                    fmu,
                    {cmd_name: 0.0, "L": 1.4, "Ldot": 0.0},
                    OUTPUTS,
                    n,
                    h,
                    parameters={"valve_type": valve_type},
                    vary=vary,
                )
                trips = us / y_us
                sub = ActuatorStepper(ActuatorParams()).substeps(h)
                name = "servovalve" if valve_type == 1 else "proportional"
                print(f"{name:13s} {h:7.0e} {sub:6d}    {us:8.2f}   {trips:6.2f}")
                if h == 1e-3 and trips > TARGET_ROUND_TRIPS:
                    ok = False
    verdict = "met" if ok else "MISSED"
    print(f"target at h = 1e-3 s: <= {TARGET_ROUND_TRIPS:.0f} yardstick round trips: {verdict}")
    return ok


def accuracy_table() -> None:
    """Max pressure error of the FMU integrator vs Radau (rtol 1e-11), two demanding scenarios."""
    scenarios = {
        "servo step 2/3 rated, Ldot=0.05, mid stroke": (1, ActuatorInputs(i=0.01, L=1.4, Ldot=0.05)),
        "servo full rated, Ldot=-0.02, near the stop": (1, ActuatorInputs(i=0.015, L=1.02, Ldot=-0.02)),
        "proportional 0.3 mm, Ldot=0.05": (2, ActuatorInputs(xs_cmd=3.0e-4, L=1.4, Ldot=0.05)),
    }
    T = 0.03
    print("\nintegrator accuracy over 30 ms from equilibrium (max |p - p_ref|, Pa; force error = x A2):")
    print("scenario                                          h [s]   h_sub [s]   max |dp| [Pa]")
    for label, (valve_type, inp) in scenarios.items():
        base = ActuatorParams(valve_type=valve_type)
        s0 = initial_state(base, inp.L)

        def rhs(t, y, base=base, inp=inp):
            r = derivatives(ActuatorState(*y), replace(inp, L=inp.L + inp.Ldot * t), base)
            return [r.dp1, r.dp2, r.dxs, r.dvs]

        ref = solve_ivp(
            rhs,
            (0.0, T),
            [s0.p1, s0.p2, s0.xs, s0.vs],
            method="Radau",
            rtol=1e-11,
            atol=[1e-3, 1e-3, 1e-14, 1e-12],
            dense_output=True,
        )
        for h, h_sub in ((1e-3, 1e-3), (1e-3, 5e-4), (1e-3, 2.5e-4), (1e-3, 1e-4), (1e-4, 1e-4)):
            stepper = ActuatorStepper(replace(base, h_sub=h_sub))
            s, err = s0, 0.0
            for k in range(round(T / h)):
                s = stepper.advance(s, replace(inp, L=inp.L + inp.Ldot * k * h), h)
                y = ref.sol((k + 1) * h)
                err = max(err, abs(s.p1 - y[0]), abs(s.p2 - y[1]))
            print(f"{label:48s} {h:7.0e}   {h_sub:8.1e}   {err:12.1f}")


if __name__ == "__main__":
    met = cost_table()
    accuracy_table()
    sys.exit(0 if met else 1)
