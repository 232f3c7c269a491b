"""Declared variables of the Setpoint FMU (no FMI) and their mapping to `SetpointParameters`."""

from __future__ import annotations

from collections.abc import Mapping

from fmus.common.variables import Variable
from fmus.common.vocabulary import DESIRED_POSE, DESIRED_TWIST, POSE, POSE_UNITS, TWIST, TWIST_UNITS
from fmus.controllers.inputs_table import NOMINAL_POSE
from fmus.controllers.setpoint.setpoint import SetpointParameters

_SP = SetpointParameters()


def _setpoint_table() -> tuple[Variable, ...]:
    params: list[Variable] = [
        Variable(
            "profile", "parameter", int(_SP.profile), "", "0 step, 1 smooth point-to-point (quintic), 2 sine"
        ),
    ]
    for k, a in enumerate(POSE):
        params.append(Variable(f"{a}_0", "parameter", float(_SP.pose_0[k]), POSE_UNITS[k], f"initial {a}"))
    for k, a in enumerate(POSE):
        params.append(
            Variable(
                f"{a}_1",
                "parameter",
                float(_SP.pose_1[k]),
                POSE_UNITS[k],
                f"final {a} (step, point-to-point)",
            )
        )
    params += [
        Variable(
            "t_start",
            "parameter",
            float(_SP.t_start),
            "s",
            "time of the step / start of the move / start of the sine",
        ),
        Variable("duration", "parameter", float(_SP.duration), "s", "duration of the point-to-point move"),
    ]
    for k, a in enumerate(POSE):
        params.append(Variable(f"amplitude_{a}", "parameter", 0.0, POSE_UNITS[k], f"sine amplitude on {a}"))
    for a in POSE:
        params.append(Variable(f"frequency_{a}", "parameter", 1.0, "Hz", f"sine frequency on {a}"))
    for a in POSE:
        params.append(Variable(f"phase_{a}", "parameter", 0.0, "rad", f"sine phase on {a}"))
    outputs = tuple(
        Variable(n, "output", NOMINAL_POSE[k], POSE_UNITS[k], f"desired {POSE[k]}")
        for k, n in enumerate(DESIRED_POSE)
    ) + tuple(
        Variable(n, "output", 0.0, TWIST_UNITS[k], f"desired {TWIST[k]} (base frame)")
        for k, n in enumerate(DESIRED_TWIST)
    )
    return tuple(params) + outputs


SETPOINT_VARIABLES = _setpoint_table()


def setpoint_parameters(values: Mapping[str, object]) -> SetpointParameters:
    """The Setpoint profile from FMU parameter values."""
    v = values
    return SetpointParameters(
        profile=int(v["profile"]),
        pose_0=tuple(float(v[f"{a}_0"]) for a in POSE),
        pose_1=tuple(float(v[f"{a}_1"]) for a in POSE),
        t_start=float(v["t_start"]),
        duration=float(v["duration"]),
        amplitude=tuple(float(v[f"amplitude_{a}"]) for a in POSE),
        frequency=tuple(float(v[f"frequency_{a}"]) for a in POSE),
        phase=tuple(float(v[f"phase_{a}"]) for a in POSE),
    )
