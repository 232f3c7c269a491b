"""Declared variables of the Environment and WrenchSetpoint FMUs (no FMI imports) and their mapping."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from fmus.common.errors import ModelError
from fmus.common.parameters import REFERENCE
from fmus.common.variables import Variable
from fmus.controllers.tables import AXES, POSE_UNITS, TWIST, TWIST_UNITS, WRENCH, WRENCH_UNITS
from fmus.environment.contact import PlaneContact, Push, pulse_timing, trapezoid

#: the top member's pose and twist (the names of PlatformDynamics' outputs)
POSE_INPUTS = AXES
TWIST_INPUTS = TWIST
WRENCH_OUTPUTS = ("f_x", "f_y", "f_z", "m_x", "m_y", "m_z")
_POSE_UNITS, _TWIST_UNITS, _WRENCH_UNITS = POSE_UNITS, TWIST_UNITS, WRENCH_UNITS
_NOMINAL = tuple(float(v) for v in REFERENCE.nominal_pose)
_STATE = POSE_INPUTS + TWIST_INPUTS

#: tool point default: the centre of the top member's upper face, 0.1 m above its CoM
TOOL_HEIGHT = 0.1
#: default surface: a horizontal ceiling 0.1 m above the tool at the nominal pose (out of reach)
PLANE_HEIGHT = _NOMINAL[2] + TOOL_HEIGHT + 0.1


def _xyz(prefix: str, values: tuple[float, float, float], unit: str, what: str) -> tuple[Variable, ...]:
    return tuple(Variable(f"{prefix}_{c}", "parameter", float(v), unit, f"{what}, {c}")
                 for c, v in zip("xyz", values, strict=True))


ENVIRONMENT_VARIABLES: tuple[Variable, ...] = (
    *_xyz("plane", (0.0, 0.0, PLANE_HEIGHT), "m", "A point of the contact plane, base frame"),
    *_xyz("normal", (0.0, 0.0, -1.0), "1",
          "Normal of the contact plane out of the environment into free space (normalised), base frame"),
    Variable("stiffness", "parameter", 1.0e7, "N/m", "Contact stiffness k (0 = no contact)"),
    Variable("damping", "parameter", 2.0e4, "N.s/m",
             "Contact damping c (normal force k delta + c delta_dot)"),
    Variable("friction", "parameter", 0.3, "1", "Coulomb friction coefficient mu"),
    Variable("v_slip", "parameter", 1.0e-3, "m/s",
             "Friction regularisation: slip speed at which friction is mu F_n / sqrt(2)"),
    *_xyz("tool", (0.0, 0.0, TOOL_HEIGHT), "m", "Tool (contact) point from the top member's CoM, top frame"),
    Variable("push_force", "parameter", 0.0, "N", "Magnitude of the scheduled push (0 = none)"),
    *_xyz("push_dir", (0.0, 0.0, 1.0), "1", "Direction of the push (normalised), base frame"),
    Variable("push_start", "parameter", 0.1, "s", "Start of the push"),
    Variable("push_duration", "parameter", 0.05, "s", "Duration of the push, edges included"),
    Variable("push_rise", "parameter", 0.0, "s", "Duration of each edge of the push (linear ramps)"),
    *(Variable(n, "input", _NOMINAL[k], _POSE_UNITS[k], f"top member {n} (PlatformDynamics output)")
      for k, n in enumerate(POSE_INPUTS)),
    *(Variable(n, "input", 0.0, _TWIST_UNITS[k], f"top member {n}, base frame (PlatformDynamics output)")
      for k, n in enumerate(TWIST_INPUTS)),
    *(Variable(n, "output", 0.0, _WRENCH_UNITS[k],
               f"{'force' if k < 3 else 'moment'} of contact + push on the top member, base frame "
               f"{'xyz'[k % 3]}, at its CoM (feeds PlatformDynamics f_ext_*/m_ext_*)", depends_on=_STATE)
      for k, n in enumerate(WRENCH_OUTPUTS)),
    Variable("penetration", "output", 0.0, "m", "Depth of the tool point below the surface (< 0: the gap)",
             depends_on=POSE_INPUTS),
    Variable("normal_force", "output", 0.0, "N", "Normal contact force (what the top member presses with)",
             depends_on=_STATE),
    Variable("friction_force", "output", 0.0, "N", "Magnitude of the friction force", depends_on=_STATE),
    Variable("push", "output", 0.0, "N", "Magnitude of the push at this time"),
)


def plane_contact(values: Mapping[str, float]) -> PlaneContact:
    """The contact from FMU parameter values (validated by PlaneContact)."""
    v = values
    return PlaneContact(
        point=(v["plane_x"], v["plane_y"], v["plane_z"]),
        normal=(v["normal_x"], v["normal_y"], v["normal_z"]),
        stiffness=v["stiffness"],
        damping=v["damping"],
        friction=v["friction"],
        v_slip=v["v_slip"],
        tool=(v["tool_x"], v["tool_y"], v["tool_z"]),
    )


def push_schedule(values: Mapping[str, float]) -> Push:
    """The push from FMU parameter values (validated by Push)."""
    v = values
    return Push(
        magnitude=v["push_force"],
        direction=(v["push_dir_x"], v["push_dir_y"], v["push_dir_z"]),
        start=v["push_start"],
        duration=v["push_duration"],
        rise=v["push_rise"],
    )


# --------------------------------------------------------------------------- WrenchSetpoint
#: the ForceController's desired-wrench inputs, fed by the WrenchSetpoint outputs of the same names
COMMAND_OUTPUTS = WRENCH
_AXES = AXES

WRENCH_SETPOINT_VARIABLES: tuple[Variable, ...] = (
    *(Variable(f"{n}_hold", "parameter", 0.0, _WRENCH_UNITS[k], f"commanded wrench on {_AXES[k]} while held")
      for k, n in enumerate(COMMAND_OUTPUTS)),
    Variable("t_start", "parameter", 0.1, "s", "Start of the ramp up"),
    Variable("duration", "parameter", 0.3, "s", "From the start of the ramp up to the end of the ramp down"),
    Variable("ramp", "parameter", 0.05, "s", "Duration of each ramp (linear)"),
    *(Variable(n, "output", 0.0, _WRENCH_UNITS[k],
               f"commanded wrench on {_AXES[k]} (ForceController input {n}): {n}_hold x trapezoid(t)")
      for k, n in enumerate(COMMAND_OUTPUTS)),
)


def command_profile(values: Mapping[str, float]) -> tuple[np.ndarray, tuple[float, float, float]]:
    """The held wrench (6,) and the (start, duration, ramp) of its trapezoid from WrenchSetpoint
    parameter values."""
    hold = np.array([float(values[f"{n}_hold"]) for n in COMMAND_OUTPUTS])
    if not np.all(np.isfinite(hold)):
        raise ModelError(f"parameters *_hold must be finite, got {hold.tolist()}")
    timing = pulse_timing(values["t_start"], values["duration"], values["ramp"],
                          ("t_start", "duration", "ramp"))
    return hold, timing


def commanded_wrench(hold: np.ndarray, timing: tuple[float, float, float], t: float) -> np.ndarray:
    """hold x trapezoid(t): the WrenchSetpoint's outputs at time t."""
    return hold * trapezoid(t, *timing)
