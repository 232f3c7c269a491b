"""The actuator's sub-step loop (`fmus.hydraulics.kernel.advance_kernel`, the one integrator of
`ActuatorStepper.advance`): compiled where numba is present, and the same source run as plain
Python (the path without numba) to rounding, over random states and inputs covering both valves,
sub-stepping, the end stops, cavitation and the relief valves; the same ModelError on failure.

The physics of the loop and of `cylinder.pressure_rates_and_jacobian` (its one source of the pressure
equations) is checked against analytic cases and finite differences in test_hydraulics_model.py."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fmus.common.errors import ModelError
from fmus.hydraulics import kernel
from fmus.hydraulics.actuator import (
    PROPORTIONAL,
    SERVO,
    ActuatorInputs,
    ActuatorParams,
    ActuatorState,
    ActuatorStepper,
)
from fmus.hydraulics.cylinder import PressureConstants

P = ActuatorParams()
REL = 1e-12
REPO = Path(__file__).resolve().parents[2]
needs_numba = pytest.mark.skipif(not kernel.AVAILABLE, reason="numba is not installed")


def random_case(rng: np.random.Generator) -> tuple[ActuatorState, ActuatorInputs]:
    """A state and inputs anywhere from cavitation to above the relief setting, limb inside and
    beyond both stroke ends, spool inside and beyond the port width."""
    p1, p2 = rng.uniform(P.p_cav - 1e4, 1.1 * P.p_relief, 2)
    xs = rng.uniform(-1.3, 1.3) * P.x_max
    vs = rng.uniform(-0.5, 0.5)
    L = rng.uniform(P.L_min - 0.01, P.L_max + 0.01)
    return ActuatorState(max(p1, P.p_cav), max(p2, P.p_cav), xs, vs), ActuatorInputs(
        i=rng.uniform(-1.5, 1.5) * P.i_rated,
        xs_cmd=rng.uniform(-1.5, 1.5) * P.x_max,
        L=L,
        Ldot=rng.uniform(-0.3, 0.3),
    )


def python_step(stepper: ActuatorStepper, state: ActuatorState, inputs: ActuatorInputs,
                h: float) -> ActuatorState:
    """`stepper.advance` with the sub-step loop run as plain Python (the path without numba)."""
    return ActuatorStepper(stepper.params, compiled=False).advance(state, inputs, h)


def test_kernel_is_compiled_when_numba_is_available() -> None:
    stepper = ActuatorStepper(P)
    assert stepper.compiled == kernel.AVAILABLE
    if kernel.AVAILABLE:
        stepper.advance(ActuatorState(1e7, 1e7), ActuatorInputs(), 1e-3)
        assert kernel.advance_kernel.signatures  # a numba dispatcher, not the Python function


def test_packed_constants_follow_the_named_fields() -> None:
    packed = kernel.pack_constants(P.k)
    assert packed.dtype == np.float64 and packed.shape == (len(PressureConstants._fields),)
    for index, name in enumerate(PressureConstants._fields):
        assert packed[index] == getattr(P.k, name)


@needs_numba
@pytest.mark.parametrize("valve_type", [SERVO, PROPORTIONAL])
@pytest.mark.parametrize("h", [1e-4, 1e-3, 2.5e-3])
def test_compiled_step_equals_the_plain_python_step(valve_type: int, h: float) -> None:
    rng = np.random.default_rng(1000 * valve_type + round(h * 1e5))
    stepper = ActuatorStepper(replace(P, valve_type=valve_type))
    moved = 0.0
    for _ in range(300):
        state, inputs = random_case(rng)
        a = stepper.advance(state, inputs, h)
        b = python_step(stepper, state, inputs, h)
        assert abs(a.p1 - b.p1) <= REL * max(abs(b.p1), 1.0)
        assert abs(a.p2 - b.p2) <= REL * max(abs(b.p2), 1.0)
        assert abs(a.xs - b.xs) <= 1e-15 * P.x_max
        assert abs(a.vs - b.vs) <= REL * max(abs(b.vs), 1e-3)
        moved = max(moved, abs(a.p1 - state.p1), abs(a.p2 - state.p2))
    assert moved > 1e5  # the cases did move the pressures


_NO_NUMBA_RUN = """
import json, math
from fmus.hydraulics import kernel
from fmus.hydraulics.actuator import ActuatorInputs, ActuatorParams, ActuatorState, ActuatorStepper
stepper = ActuatorStepper(ActuatorParams())
s = ActuatorState(12.7e6, 8.6e6)
for k in range(200):
    t = k * 1e-3
    s = stepper.advance(s, ActuatorInputs(i=0.01 * math.sin(30 * t), L=1.4 + 0.3 * math.sin(4 * t),
                                          Ldot=1.2 * math.cos(4 * t)), 1e-3)
print(json.dumps({"compiled": stepper.compiled, "numba": kernel.AVAILABLE,
                  "dispatcher": hasattr(kernel.advance_kernel, "signatures"),
                  "state": [s.p1, s.p2, s.xs, s.vs]}))
"""


def _run_trajectory(env: dict[str, str]) -> dict:
    done = subprocess.run([sys.executable, "-c", _NO_NUMBA_RUN], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=300, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_without_numba_the_same_source_runs_as_plain_python() -> None:
    """STEWART_NO_NUMBA=1 in a fresh interpreter: no dispatcher, and 200 chained steps of a moving
    limb end where the compiled path (or the plain one in this process) ends, to rounding."""
    env = {**os.environ, "STEWART_NO_NUMBA": "1"}
    plain = _run_trajectory(env)
    assert plain["compiled"] is False and plain["numba"] is False and plain["dispatcher"] is False
    here = _run_trajectory({k: v for k, v in os.environ.items() if k != "STEWART_NO_NUMBA"})
    assert here["compiled"] == kernel.AVAILABLE
    p1, p2, xs, _ = plain["state"]
    assert p1 != 12.7e6 and p2 != 8.6e6
    for a, b, scale in zip(here["state"], plain["state"], (p1, p2, P.x_max, 1.0), strict=True):
        assert abs(a - b) <= 1e-9 * abs(scale)


@pytest.mark.parametrize("compiled", [True, False])
def test_non_finite_pressure_raises_the_model_error(compiled: bool) -> None:
    if compiled and not kernel.AVAILABLE:
        pytest.skip("numba is not installed")
    stepper = ActuatorStepper(P)

    def step(state: ActuatorState, inputs: ActuatorInputs, h: float) -> ActuatorState:
        return stepper.advance(state, inputs, h) if compiled else python_step(stepper, state, inputs, h)

    failed = r"^pressure integration failed \(p1=nan, p2=.*check the parameters$"
    with pytest.raises(ModelError, match=failed):
        step(ActuatorState(math.nan, 1e7), ActuatorInputs(), 1e-3)
    with pytest.raises(ModelError, match=r"^input Ldot is not finite"):
        step(ActuatorState(1e7, 1e7), ActuatorInputs(Ldot=math.inf), 1e-3)
    with pytest.raises(ModelError, match=r"^step size h must be > 0"):
        step(ActuatorState(1e7, 1e7), ActuatorInputs(), 0.0)
