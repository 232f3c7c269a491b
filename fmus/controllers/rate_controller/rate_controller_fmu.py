"""RateController FMU: eq. (9) of the paper (fmus.controllers.rate_controller.rate_control) as an FMU."""

from __future__ import annotations

from typing import Any

from fmus.common.geometry_table import geometry_from_values
from fmus.common.kinematics import Geometry
from fmus.common.slave import TableSlave, real_index, real_slots
from fmus.common.variables import names
from fmus.common.vocabulary import (
    DESIRED_POSE,
    DESIRED_TWIST,
    LIMB_LENGTH,
    LIMB_RATE,
    RATE_CONTROLLER_OUTPUTS,
)
from fmus.controllers.rate_controller.rate_control import RateControlLaw
from fmus.controllers.rate_controller.table import RATE_CONTROLLER_VARIABLES, rate_gains

#: the law's inputs pose_d, twist_d, L, Ldot (six each), taken from the table of Reals in one indexing
_LAW_INDEX = real_index(
    RATE_CONTROLLER_VARIABLES, (*DESIRED_POSE, *DESIRED_TWIST, *names(LIMB_LENGTH, 6), *names(LIMB_RATE, 6))
)
_CURRENT, _L_D, _LDOT_D = (real_slots(RATE_CONTROLLER_VARIABLES, names(n, 6))
                           for n in RATE_CONTROLLER_OUTPUTS)


class RateController(TableSlave):
    """Static law sampled at each doStep with the inputs at the start of the step (zero-order hold)."""

    VARIABLES = RATE_CONTROLLER_VARIABLES
    description = "Rate-based scheme: six servovalve currents from limb length and rate errors"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.geometry = Geometry.reference()
        self.law: RateControlLaw | None = None  # built once the parameters are set (setup)

    def setup(self) -> None:
        v = self.values
        self.geometry = geometry_from_values(v)
        self.law = RateControlLaw(self.geometry, rate_gains(v))
        self._evaluate()

    def step(self, t: float, h: float) -> None:
        self._evaluate()

    def feedthrough(self) -> None:
        """The currents depend directly on the inputs: re-evaluate the law at the new inputs."""
        self._evaluate()

    def _evaluate(self) -> None:
        r = self.reals
        inputs = r[_LAW_INDEX]  # a new array per call: the law gets views of it only
        current, L_d, Ldot_d = self.law.evaluate(inputs[0:6], inputs[6:12], inputs[12:18], inputs[18:24])
        r[_CURRENT] = current
        r[_L_D] = L_d
        r[_LDOT_D] = Ldot_d
