"""ForceController FMU: eqs. (10)-(11), feed-forward and force control (fmus.controllers.force_control)."""

from __future__ import annotations

from typing import Any

import numpy as np
from pythonfmu.enums import Fmi2Status

from fmus.common.geometry_table import geometry_from_values
from fmus.common.kinematics import Geometry
from fmus.common.slave import TableSlave
from fmus.controllers.force_control import ForceControlLaw
from fmus.controllers.tables import (
    AXES,
    DESIRED_POSE,
    DESIRED_TWIST,
    FORCE_CONTROLLER_VARIABLES,
    MEASURED_POSE,
    MEASURED_TWIST,
    WRENCH,
    force_settings,
)


class ForceController(TableSlave):
    """Static law sampled at each doStep with the inputs at the start of the step (zero-order hold);
    the weight estimate and the forward-kinematics seed are internal state (saved with the FMU state)."""

    VARIABLES = FORCE_CONTROLLER_VARIABLES
    description = (
        "Force-based scheme: six proportional-valve spool commands from task-space PD and force loops"
    )

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.geometry = Geometry.reference()
        self.law: ForceControlLaw | None = None
        self.cond_warned = False

    def _get(self, names: tuple[str, ...]) -> np.ndarray:
        return np.array([self.values[n] for n in names], dtype=float)

    def setup(self) -> None:
        v = self.values
        gains, limits, options = force_settings(v)
        self.geometry = geometry_from_values(v)
        self.law = ForceControlLaw(self.geometry, gains, limits, options, self._get(MEASURED_POSE))
        self.cond_warned = False
        self._evaluate(None)

    def step(self, t: float, h: float) -> None:
        self._evaluate(t)

    def feedthrough(self) -> None:
        """The spool commands depend directly on the inputs: re-evaluate the law at the new inputs
        (no sample for the weight estimate: that happens once per doStep)."""
        self._evaluate(None)

    def _evaluate(self, t: float | None) -> None:
        # t None (initialisation): outputs from the initial inputs, no sample for the weight estimate
        out = self.law.evaluate(
            -np.inf if t is None else t,
            self._get(DESIRED_POSE),
            self._get(DESIRED_TWIST),
            self._get(MEASURED_POSE),
            self._get(MEASURED_TWIST),
            self.vec("F_meas", 6),
            self.vec("L", 6),
            self.vec("Ldot", 6),
            self._get(WRENCH),
        )
        self.set_vec("xs", out.xs)
        self.set_vec("F_des", out.F_des)
        self.values["cond_H"] = out.cond_H
        for a, value in zip(AXES, self.law.w_ff, strict=True):
            self.values[f"ff_{a}"] = float(value)
        if out.cond_H > self.law.limits.warn and not self.cond_warned:
            self.log(
                f"{self.instance_name}: cond_H = {out.cond_H:.4g} > cond_H_warn = {self.law.limits.warn:.4g}",
                Fmi2Status.warning,
            )
        self.cond_warned = out.cond_H > self.law.limits.warn
