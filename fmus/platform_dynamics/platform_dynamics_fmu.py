"""PlatformDynamics FMU: the thin adapter around `fmus.platform_dynamics.rigid_body` (no physics)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fmus.common.errors import ModelError
from fmus.common.geometry_table import geometry_from_values
from fmus.common.slave import TableSlave, real_index, real_slots
from fmus.common.substeps import substeps
from fmus.common.vocabulary import EXTERNAL_WRENCH, STATE
from fmus.platform_dynamics.rigid_body import MAX_H_CONDITION, RigidBodyModel
from fmus.platform_dynamics.table import (
    FORCE_INPUTS,
    LENGTH_OUTPUTS,
    RATE_OUTPUTS,
    VARIABLES,
    initial_pose,
    rigid_body_parameters,
)

_STATE_OUTPUTS = STATE
_OUTPUTS = (*_STATE_OUTPUTS, *LENGTH_OUTPUTS, *RATE_OUTPUTS)  # the layout of RigidBodyModel.advance
_INPUTS = real_index(VARIABLES, (*FORCE_INPUTS, *EXTERNAL_WRENCH))  # forces F[1..6], then the external wrench
_OUTPUT_SLOTS = real_slots(VARIABLES, _OUTPUTS)
DESCRIPTION = "Rigid-body dynamics of a 6-6 Stewart platform (Nanua 1990, compact 6x6 form)"


class PlatformDynamics(TableSlave):
    """Top member and six two-part limbs; inputs F[1..6] (N) and the external wrench f_ext_*, m_ext_*
    (N, N m), outputs pose, twist, L, Ldot."""

    VARIABLES = VARIABLES
    STATE = ("y",)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        # Fmi2Slave.__init__ sets the instance attribute to None, so a class attribute is shadowed
        self.description = DESCRIPTION
        self.model: RigidBodyModel | None = None
        self.y = np.zeros(12)
        self.h_internal = 1e-3
        self._substeps: tuple[float, float, int] = (math.nan, math.nan, 1)  # (h, h_internal, count)

    # ------------------------------------------------------------------ hooks
    def setup(self) -> None:
        v = self.values
        geometry = geometry_from_values(v)
        params = rigid_body_parameters(v)
        h_internal = float(v["h_internal"])
        if not (math.isfinite(h_internal) and h_internal > 0.0):
            raise ModelError(f"parameter h_internal must be positive, got {h_internal}")
        pose0 = initial_pose(v)
        model = RigidBodyModel(geometry, params)
        model.check_pose(pose0, max_condition=MAX_H_CONDITION, what="initial pose (x0..gamma0)")
        self.model = model
        self.h_internal = h_internal
        self.y = np.concatenate([pose0, np.zeros(6)])
        self.set_vec("F_hold", model.holding_forces(pose0))
        self._write_outputs()

    def step(self, t: float, h: float) -> None:
        if not (math.isfinite(h) and h > 0.0):
            raise ModelError(f"communication step size must be positive, got {h}")
        inputs = self.reals[_INPUTS]  # a new array per call: views of it only
        forces, wrench = inputs[:6], inputs[6:]
        if self._substeps[:2] != (h, self.h_internal):  # the same h at every step: counted once
            self._substeps = (h, self.h_internal, substeps(h, self.h_internal, "h_internal"))
        n = self._substeps[2]
        # n RK4 sub-steps + L, Ldot at the end (numba kernel, numpy fallback); raises ModelError
        # (state non-finite, singular pose) before anything is committed
        out = self.model.advance(self.y, forces, h / n, n, wrench)
        self.y = out[:12]  # committed only after the whole step succeeded
        self.reals[_OUTPUT_SLOTS] = out

    # ------------------------------------------------------------------ outputs
    def _write_outputs(self) -> None:
        y = self.y
        L, Ldot = self.model.limb_lengths_and_rates(y[:6], y[6:])
        self.reals[_OUTPUT_SLOTS] = np.concatenate([y, L, Ldot])
