"""The geometry parameters shared by every FMU that needs the joint layout (no FMI imports).

PlatformDynamics and both controllers declare these same parameters, so one parameter file binds the
same geometry to the plant and to the controllers' kinematics.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from fmus.common.errors import ModelError
from fmus.common.kinematics import Geometry
from fmus.common.parameters import REFERENCE, JointLayout
from fmus.common.variables import Variable

_J = REFERENCE.joints

GEOMETRY_VARIABLES: tuple[Variable, ...] = (
    Variable("base_radius", "parameter", _J.base_radius, "m", "Radius of the base joint circle"),
    Variable("top_radius", "parameter", _J.top_radius, "m", "Radius of the top joint circle"),
    Variable("base_half_spread", "parameter", math.radians(_J.base_half_spread_deg), "rad",
             "Half the angle between the two joints of a base pair"),
    Variable("top_half_spread", "parameter", math.radians(_J.top_half_spread_deg), "rad",
             "Half the angle between the two joints of a top pair"),
    Variable("top_joint_height", "parameter", _J.top_joint_height, "m",
             "Height of the top joint plane above the top member's CoM (top frame z)"),
    Variable("top_offset_x", "parameter", _J.top_offset_x, "m",
             "Centre of the top joint circle relative to the top member's CoM, top frame x"),
    Variable("top_offset_y", "parameter", _J.top_offset_y, "m",
             "Centre of the top joint circle relative to the top member's CoM, top frame y"),
)

GEOMETRY_NAMES = tuple(v.name for v in GEOMETRY_VARIABLES)


def geometry_from_values(values: Mapping[str, float]) -> Geometry:
    """The joint positions generated from the geometry parameters in `values`."""
    for name in GEOMETRY_NAMES:
        if not math.isfinite(float(values[name])):
            raise ModelError(f"parameter {name} is not finite ({values[name]})")
    for name in ("base_radius", "top_radius"):
        if not float(values[name]) > 0.0:
            raise ModelError(f"parameter {name} must be positive (got {values[name]} m)")
    for name in ("base_half_spread", "top_half_spread"):
        # the pairs sit 120 deg apart: 0 < half spread < 60 deg keeps all six joints apart
        if not 0.0 < float(values[name]) < math.radians(60.0):
            raise ModelError(
                f"parameter {name} must lie strictly between 0 and 60 deg (pi/3 rad) so that the six "
                f"joints are distinct (got {values[name]} rad)"
            )
    layout = JointLayout(
        base_radius=float(values["base_radius"]),
        top_radius=float(values["top_radius"]),
        base_half_spread_deg=math.degrees(float(values["base_half_spread"])),
        top_half_spread_deg=math.degrees(float(values["top_half_spread"])),
        top_joint_height=float(values["top_joint_height"]),
        top_offset_x=float(values["top_offset_x"]),
        top_offset_y=float(values["top_offset_y"]),
    )
    return Geometry.from_layout(layout)
