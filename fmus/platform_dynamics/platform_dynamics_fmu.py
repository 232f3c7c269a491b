"""PlatformDynamics FMU: the thin adapter around `fmus.platform_dynamics.rigid_body` (no physics)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fmus.common.errors import ModelError
from fmus.common.kinematics import Geometry
from fmus.common.parameters import JointLayout
from fmus.common.slave import TableSlave
from fmus.platform_dynamics.rigid_body import MAX_H_CONDITION, RigidBodyModel, RigidBodyParameters
from fmus.platform_dynamics.table import (
    FORCE_INPUTS,
    LENGTH_OUTPUTS,
    POSE0,
    POSE_OUTPUTS,
    RATE_OUTPUTS,
    TWIST_OUTPUTS,
    VARIABLES,
)

_STATE_OUTPUTS = POSE_OUTPUTS + TWIST_OUTPUTS
DESCRIPTION = "Rigid-body dynamics of a 6-6 Stewart platform (Nanua 1990, compact 6x6 form)"


def substeps(h: float, h_internal: float) -> int:
    """ceil(h / h_internal) with a relative tolerance of 1e-9, so that h = 3 * h_internal gives 3."""
    return max(1, math.ceil(h / h_internal * (1.0 - 1e-9)))


class PlatformDynamics(TableSlave):
    """Top member and six two-part limbs; inputs F[1..6] (N), outputs pose, twist, L, Ldot."""

    VARIABLES = VARIABLES

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        # Fmi2Slave.__init__ sets the instance attribute to None, so a class attribute is shadowed
        self.description = DESCRIPTION
        self.model: RigidBodyModel | None = None
        self.y = np.zeros(12)
        self.h_internal = 1e-3

    # ------------------------------------------------------------------ hooks
    def setup(self) -> None:
        v = self.values
        layout = JointLayout(
            base_radius=float(v["base_radius"]),
            top_radius=float(v["top_radius"]),
            base_half_spread_deg=math.degrees(float(v["base_half_spread"])),
            top_half_spread_deg=math.degrees(float(v["top_half_spread"])),
            top_joint_height=float(v["top_joint_height"]),
        )
        for name in ("base_radius", "top_radius", "base_half_spread", "top_half_spread", "top_joint_height"):
            if not math.isfinite(float(v[name])):
                raise ModelError(f"parameter {name} is not finite ({v[name]})")
        geometry = Geometry.from_layout(layout)
        params = RigidBodyParameters(
            mass=v["top_mass"],
            J_top=np.array(
                [
                    [v["top_Jxx"], -v["top_Jxy"], -v["top_Jxz"]],
                    [-v["top_Jxy"], v["top_Jyy"], -v["top_Jyz"]],
                    [-v["top_Jxz"], -v["top_Jyz"], v["top_Jzz"]],
                ],
                dtype=float,
            ),
            m_lower=v["m_lower"],
            b_lower=v["b_lower"],
            J_lower=v["J_lower"],
            m_upper=v["m_upper"],
            b_upper=v["b_upper"],
            J_upper=v["J_upper"],
            J_upper_axial=v["J_upper_axial"],
            gravity=v["gravity"],
        )
        h_internal = float(v["h_internal"])
        if not (math.isfinite(h_internal) and h_internal > 0.0):
            raise ModelError(f"parameter h_internal must be positive, got {h_internal}")
        pose0 = np.array([float(v[n]) for n in POSE0])
        model = RigidBodyModel(geometry, params)
        model.check_pose(pose0, max_condition=MAX_H_CONDITION, what="initial pose (x0..gamma0)")
        self.model = model
        self.h_internal = h_internal
        self.y = np.concatenate([pose0, np.zeros(6)])
        self._write_outputs()

    def step(self, t: float, h: float) -> None:
        if not (math.isfinite(h) and h > 0.0):
            raise ModelError(f"communication step size must be positive, got {h}")
        v = self.values
        forces = np.array([v[n] for n in FORCE_INPUTS], dtype=float)
        n = substeps(h, self.h_internal)
        dt = h / n
        y = self.y
        for _ in range(n):
            y = self.model.rk4_step(y, forces, dt)
        if not np.all(np.isfinite(y)):
            raise ModelError("the state became non-finite")
        self.y = y  # committed only after the whole step succeeded
        self._write_outputs()

    # ------------------------------------------------------------------ outputs
    def _write_outputs(self) -> None:
        y = self.y
        L, Ldot = self.model.limb_lengths_and_rates(y[:6], y[6:])
        v = self.values
        for name, value in zip(_STATE_OUTPUTS, y.tolist(), strict=True):
            v[name] = value
        for name, value in zip(LENGTH_OUTPUTS, L.tolist(), strict=True):
            v[name] = value
        for name, value in zip(RATE_OUTPUTS, Ldot.tolist(), strict=True):
            v[name] = value
