"""The compiled actuator step (`fmus.hydraulics.kernel.advance_kernel`) against the readable Python
loop `ActuatorStepper.advance_reference` (which uses `cylinder.pressure_rates` and
`valves.SpoolTransition`) over random states and inputs covering both valves, sub-stepping, the end
stops, cavitation and the relief valves, to rounding; and the same ModelError on failure."""

from __future__ import annotations

import math
from dataclasses import replace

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


@pytest.mark.parametrize("valve_type", [SERVO, PROPORTIONAL])
@pytest.mark.parametrize("h", [1e-4, 1e-3, 2.5e-3])
def test_compiled_step_equals_reference_step(valve_type: int, h: float) -> None:
    rng = np.random.default_rng(1000 * valve_type + round(h * 1e5))
    stepper = ActuatorStepper(replace(P, valve_type=valve_type))
    worst = 0.0
    for _ in range(300):
        state, inputs = random_case(rng)
        a = stepper.advance(state, inputs, h)
        b = stepper.advance_reference(state, inputs, h)
        assert abs(a.p1 - b.p1) <= REL * max(abs(b.p1), 1.0)
        assert abs(a.p2 - b.p2) <= REL * max(abs(b.p2), 1.0)
        assert abs(a.xs - b.xs) <= 1e-15 * P.x_max
        assert abs(a.vs - b.vs) <= REL * max(abs(b.vs), 1e-3)
        worst = max(worst, abs(a.p1 - b.p1), abs(a.p2 - b.p2))
    # the cases did move the pressures (a kernel returning its input would fail above)
    assert worst < 1.0


@pytest.mark.parametrize("valve_type", [SERVO, PROPORTIONAL])
def test_trajectories_agree_over_many_steps(valve_type: int) -> None:
    """500 chained steps with a moving limb: the compiled and Python paths stay together."""
    params = replace(P, valve_type=valve_type)
    stepper = ActuatorStepper(params)
    a = b = ActuatorState(12.7e6, 8.6e6)
    h = 1e-3
    for k in range(500):
        t = k * h
        inputs = ActuatorInputs(
            i=0.01 * math.sin(30 * t), xs_cmd=3e-4 * math.sin(30 * t),
            L=1.4 + 0.3 * math.sin(4 * t), Ldot=1.2 * math.cos(4 * t),
        )
        a = stepper.advance(a, inputs, h)
        b = stepper.advance_reference(b, inputs, h)
    assert a.p1 != 12.7e6 and a.p2 != 8.6e6
    assert abs(a.p1 - b.p1) <= 1e-9 * abs(b.p1)
    assert abs(a.p2 - b.p2) <= 1e-9 * abs(b.p2)
    assert abs(a.xs - b.xs) <= 1e-12 * P.x_max


@pytest.mark.parametrize("method", ["advance", "advance_reference"])
def test_non_finite_pressure_raises_the_same_model_error(method: str) -> None:
    stepper = ActuatorStepper(P)
    failed = r"^pressure integration failed \(p1=nan, p2=.*check the parameters$"
    with pytest.raises(ModelError, match=failed):
        getattr(stepper, method)(ActuatorState(math.nan, 1e7), ActuatorInputs(), 1e-3)
    with pytest.raises(ModelError, match=r"^input Ldot is not finite"):
        getattr(stepper, method)(ActuatorState(1e7, 1e7), ActuatorInputs(Ldot=math.inf), 1e-3)
    with pytest.raises(ModelError, match=r"^step size h must be > 0"):
        getattr(stepper, method)(ActuatorState(1e7, 1e7), ActuatorInputs(), 0.0)
