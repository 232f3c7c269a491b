"""The inputs the RateController and ForceController tables share: the desired pose and twist, and the
nominal limb lengths (start values of the L inputs). No FMI."""

from __future__ import annotations

import numpy as np

from fmus.common.kinematics import Geometry, inverse_kinematics
from fmus.common.parameters import REFERENCE
from fmus.common.variables import Variable
from fmus.common.vocabulary import DESIRED_POSE, DESIRED_TWIST, POSE, POSE_UNITS, TWIST, TWIST_UNITS

NOMINAL_POSE = tuple(float(v) for v in REFERENCE.nominal_pose)
#: limb lengths at the nominal pose: the start values of the L inputs (zero error when run alone)
NOMINAL_LENGTHS = tuple(
    float(v) for v in inverse_kinematics(Geometry.reference(), np.array(REFERENCE.nominal_pose)).length
)


def desired_inputs() -> tuple[Variable, ...]:
    """The twelve desired pose and twist inputs (fed by the Setpoint's outputs of the same names)."""
    pose = tuple(
        Variable(
            n, "input", NOMINAL_POSE[k], POSE_UNITS[k], f"desired {POSE[k]} (base frame, Z-Y-X Euler angles)"
        )
        for k, n in enumerate(DESIRED_POSE)
    )
    twist = tuple(
        Variable(n, "input", 0.0, TWIST_UNITS[k], f"desired {TWIST[k]} (twist in the base frame)")
        for k, n in enumerate(DESIRED_TWIST)
    )
    return pose + twist
