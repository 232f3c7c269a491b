"""ForceController FMU: eqs. (10)-(11), feed-forward and force control (force_control.py beside it)."""

from __future__ import annotations

from typing import Any

from fmus.common.geometry_table import geometry_from_values
from fmus.common.kinematics import Geometry
from fmus.common.slave import TableSlave, real_index, real_slots
from fmus.common.variables import names
from fmus.common.vocabulary import (
    COMMANDED_WRENCH,
    DESIRED_LIMB_FORCE,
    DESIRED_POSE,
    DESIRED_TWIST,
    LIMB_LENGTH,
    LIMB_RATE,
    MEASURED_FORCE,
    POSE,
    SPOOL_COMMAND,
    TWIST,
)
from fmus.controllers.force_controller.force_control import ForceControlLaw, ForceLawOutput
from fmus.controllers.force_controller.table import FORCE_CONTROLLER_VARIABLES, force_settings

#: the law's inputs in the order of `ForceControlLaw.evaluate` (pose_d, twist_d, pose, twist, F_meas,
#: L, Ldot, wrench_d): six values each, taken from the table of Reals in one indexing
_LAW_INPUTS = (DESIRED_POSE, DESIRED_TWIST, POSE, TWIST, names(MEASURED_FORCE, 6), names(LIMB_LENGTH, 6),
               names(LIMB_RATE, 6), COMMANDED_WRENCH)
_V = FORCE_CONTROLLER_VARIABLES
_LAW_INDEX = real_index(_V, [name for group in _LAW_INPUTS for name in group])
_LAW_SLICES = tuple(slice(6 * k, 6 * k + 6) for k in range(len(_LAW_INPUTS)))  # each group's six
_POSE_INDEX = real_index(_V, POSE)
_XS, _F_DES = real_slots(_V, names(SPOOL_COMMAND, 6)), real_slots(_V, names(DESIRED_LIMB_FORCE, 6))
_COND_H = real_index(_V, ["cond_H"])[0]
_FEEDFORWARD = real_slots(_V, [f"ff_{a}" for a in POSE])


class ForceController(TableSlave):
    """Static law sampled at each doStep with the inputs at the start of the step (zero-order hold);
    the weight estimate and the forward-kinematics seed are internal state (saved with the FMU state).

    `time` is the current communication point (the start time, then t + h after each doStep(t, h)):
    feed-through reads evaluate the law there, without taking a sample, so they give what the next
    doStep will output for the same inputs. The `ff_*` outputs (no direct dependency) are written by
    initialisation and doStep only: the feed-forward of the last sampling instant."""

    VARIABLES = FORCE_CONTROLLER_VARIABLES
    STATE = ("time", "cond_warned", "law.seed_pose", "law.w_ff", "law.estimator.wrench_sum",
             "law.estimator.samples", "law.estimator.weight_sum", "law.estimator.unit_step")
    description = (
        "Force-based scheme: six proportional-valve spool commands from task-space PD and force loops"
    )

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.geometry = Geometry.reference()
        self.law: ForceControlLaw | None = None
        self.cond_warned = False
        self.time = 0.0

    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self.time = float(start_time)
        self.request_setup()

    def setup(self) -> None:
        v = self.values
        gains, limits, options = force_settings(v)
        self.geometry = geometry_from_values(v)
        self.law = ForceControlLaw(self.geometry, gains, limits, options, self.reals[_POSE_INDEX])
        self.cond_warned = False
        self._sampled(self._evaluate(self.time, sample=False))

    def step(self, t: float, h: float) -> None:
        self._sampled(self._evaluate(t, sample=True, step=h))
        self.time = t + h

    def feedthrough(self) -> None:
        """The spool commands depend directly on the inputs: the law at the new inputs and the current
        communication point; no sample, no state change (that happens once per doStep)."""
        self._evaluate(self.time, sample=False)

    def _evaluate(self, t: float, sample: bool, step: float | None = None) -> ForceLawOutput:
        r = self.reals
        inputs = r[_LAW_INDEX]  # a new array per call: the law gets views of it only
        out = self.law.evaluate(t, *[inputs[k] for k in _LAW_SLICES], sample=sample, step=step)
        r[_XS] = out.xs
        r[_F_DES] = out.F_des
        r[_COND_H] = out.cond_H
        return out

    def _sampled(self, out: ForceLawOutput) -> None:
        """After initialisation or a doStep: the feed-forward outputs and the conditioning warning."""
        self.reals[_FEEDFORWARD] = self.law.w_ff
        if out.cond_H > self.law.limits.warn and not self.cond_warned:
            self.warn(f"cond_H = {out.cond_H:.4g} > cond_H_warn = {self.law.limits.warn:.4g}")
        self.cond_warned = out.cond_H > self.law.limits.warn
