"""Declared variables of the WrenchSetpoint FMU (no FMI imports) and their mapping.

Its outputs are the ForceController's desired-wrench inputs of the same names (COMMANDED_WRENCH)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from fmus.common.errors import ModelError
from fmus.common.variables import Variable
from fmus.common.vocabulary import COMMANDED_WRENCH, POSE, WRENCH_UNITS
from fmus.environment.contact import pulse_timing, trapezoid

WRENCH_SETPOINT_VARIABLES: tuple[Variable, ...] = (
    *(
        Variable(f"{n}_hold", "parameter", 0.0, WRENCH_UNITS[k], f"commanded wrench on {POSE[k]} while held")
        for k, n in enumerate(COMMANDED_WRENCH)
    ),
    Variable("t_start", "parameter", 0.1, "s", "Start of the ramp up"),
    Variable("duration", "parameter", 0.3, "s", "From the start of the ramp up to the end of the ramp down"),
    Variable("ramp", "parameter", 0.05, "s", "Duration of each ramp (linear)"),
    *(
        Variable(
            n,
            "output",
            0.0,
            WRENCH_UNITS[k],
            f"commanded wrench on {POSE[k]} (ForceController input {n}): {n}_hold x trapezoid(t)",
        )
        for k, n in enumerate(COMMANDED_WRENCH)
    ),
)


def command_profile(values: Mapping[str, float]) -> tuple[np.ndarray, tuple[float, float, float]]:
    """The held wrench (6,) and the (start, duration, ramp) of its trapezoid from WrenchSetpoint
    parameter values."""
    hold = np.array([float(values[f"{n}_hold"]) for n in COMMANDED_WRENCH])
    if not np.all(np.isfinite(hold)):
        raise ModelError(f"parameters *_hold must be finite, got {hold.tolist()}")
    timing = pulse_timing(
        values["t_start"], values["duration"], values["ramp"], ("t_start", "duration", "ramp")
    )
    return hold, timing


def commanded_wrench(hold: np.ndarray, timing: tuple[float, float, float], t: float) -> np.ndarray:
    """hold x trapezoid(t): the WrenchSetpoint's outputs at time t."""
    return hold * trapezoid(t, *timing)
