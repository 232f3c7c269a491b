"""Declared variables of the RateController FMU (no FMI), its default gains and their mapping."""

from __future__ import annotations

from collections.abc import Mapping

from fmus.common.geometry_table import GEOMETRY_VARIABLES
from fmus.common.variables import Variable, vector
from fmus.common.vocabulary import (
    DESIRED,
    DESIRED_LIMB_LENGTH,
    DESIRED_LIMB_RATE,
    DESIRED_POSE,
    LIMB_LENGTH,
    LIMB_RATE,
    N_LIMBS,
    VALVE_CURRENT,
    limb_pattern,
)
from fmus.controllers.inputs_table import NOMINAL_LENGTHS, desired_inputs
from fmus.controllers.rate_controller.rate_control import RateGains

#: the FMU's start gains (A/m, A.s/m): 0.1414 (proposal) x sqrt(2) (tuning); how they were chosen and
#: the test that checks them: fmus/controllers/design/gains.py
DEFAULT_RATE_GAINS = RateGains(kp=0.200, kv=0.0)


def _rate_table() -> tuple[Variable, ...]:
    g = DEFAULT_RATE_GAINS
    params = GEOMETRY_VARIABLES + (
        Variable("kp", "parameter", g.kp, "A/m", "current per metre of limb length error (eq. 9)"),
        Variable("kv", "parameter", g.kv, "A.s/m", "current per m/s of limb rate error (eq. 9)"),
        Variable("rated_current", "parameter", g.rated_current, "A", "saturation of the valve currents"),
    )
    inputs = (
        desired_inputs()
        + vector(LIMB_LENGTH, N_LIMBS, "input", NOMINAL_LENGTHS, "m", "measured length of limb {i}")
        + vector(LIMB_RATE, N_LIMBS, "input", 0.0, "m/s", "measured rate of limb {i}")
    )
    outputs = (
        vector(
            VALVE_CURRENT,
            N_LIMBS,
            "output",
            0.0,
            "A",
            "servovalve current of limb {i}: sat(-kp (L - L_d) - kv (Ldot - Ldot_d)), positive extends",
            depends_on=(limb_pattern(LIMB_LENGTH), limb_pattern(LIMB_RATE), *DESIRED),
        )
        + vector(
            DESIRED_LIMB_LENGTH,
            N_LIMBS,
            "output",
            NOMINAL_LENGTHS,
            "m",
            "desired length of limb {i} (inverse kinematics)",
            depends_on=DESIRED_POSE,
        )
        + vector(
            DESIRED_LIMB_RATE,
            N_LIMBS,
            "output",
            0.0,
            "m/s",
            "desired rate of limb {i}, H(pose_d)^T twist_d",
            depends_on=DESIRED,
        )
    )
    return params + inputs + outputs


RATE_CONTROLLER_VARIABLES = _rate_table()


def rate_gains(values: Mapping[str, object]) -> RateGains:
    """The rate scheme's gains (eq. 9) from FMU parameter values."""
    return RateGains(float(values["kp"]), float(values["kv"]), float(values["rated_current"]))
