"""Declared variables of the Environment FMU (no FMI imports) and their mapping."""

from __future__ import annotations

from collections.abc import Mapping

from fmus.common.parameters import REFERENCE
from fmus.common.variables import Variable
from fmus.common.vocabulary import (
    ENVIRONMENT_WRENCH,
    POSE,
    POSE_UNITS,
    STATE,
    TWIST,
    TWIST_UNITS,
    WRENCH_UNITS,
)
from fmus.environment.contact import PlaneContact, Push

_NOMINAL = tuple(float(v) for v in REFERENCE.nominal_pose)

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
    *(Variable(n, "input", _NOMINAL[k], POSE_UNITS[k], f"top member {n} (PlatformDynamics output)")
      for k, n in enumerate(POSE)),
    *(Variable(n, "input", 0.0, TWIST_UNITS[k], f"top member {n}, base frame (PlatformDynamics output)")
      for k, n in enumerate(TWIST)),
    *(Variable(n, "output", 0.0, WRENCH_UNITS[k],
               f"{'force' if k < 3 else 'moment'} of contact + push on the top member, base frame "
               f"{'xyz'[k % 3]}, at its CoM (feeds PlatformDynamics f_ext_*/m_ext_*)", depends_on=STATE)
      for k, n in enumerate(ENVIRONMENT_WRENCH)),
    Variable("penetration", "output", 0.0, "m", "Depth of the tool point below the surface (< 0: the gap)",
             depends_on=POSE),
    Variable("normal_force", "output", 0.0, "N", "Normal contact force (what the top member presses with)",
             depends_on=STATE),
    Variable("friction_force", "output", 0.0, "N", "Magnitude of the friction force", depends_on=STATE),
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
