"""Environment FMU: the thin adapter around `fmus.environment.contact` (no physics); each step is one
call of the compiled kernel `fmus.environment.kernel` on constants packed at set-up."""

from __future__ import annotations

from typing import Any

import numpy as np

from fmus.common.slave import TableSlave, real_index, real_slots
from fmus.common.vocabulary import ENVIRONMENT_WRENCH, POSE, TWIST
from fmus.environment.contact import PlaneContact, Push
from fmus.environment.kernel import (
    FRICTION_FORCE,
    NORMAL_FORCE,
    OUTPUT_SIZE,
    PENETRATION,
    PUSH,
    WRENCH,
    environment_outputs,
    pack,
)
from fmus.environment.table import ENVIRONMENT_VARIABLES, plane_contact, push_schedule

_V = ENVIRONMENT_VARIABLES
_POSE, _TWIST, _WRENCH = real_index(_V, POSE), real_index(_V, TWIST), real_slots(_V, ENVIRONMENT_WRENCH)
_SCALARS = real_index(_V, ("penetration", "normal_force", "friction_force", "push"))
_SCALAR_ENTRIES = np.array([PENETRATION, NORMAL_FORCE, FRICTION_FORCE, PUSH])  # in environment_outputs
DESCRIPTION = "Compliant plane contact with Coulomb friction and a scheduled push on the top member"


class Environment(TableSlave):
    """Inputs: the top member's pose and twist; outputs: the wrench of contact + push at its CoM.

    The outputs are algebraic in the inputs (direct feed-through); after doStep(t, h) they are those
    of time t + h, recomputed when new inputs are set."""

    VARIABLES = ENVIRONMENT_VARIABLES
    STATE = ("start_time", "time")

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.description = DESCRIPTION
        self.start_time = 0.0
        self.time = 0.0
        self.contact: PlaneContact | None = None
        self.push_schedule: Push | None = None
        self._packed: np.ndarray | None = None  # contact and push as the kernel reads them
        self._pose = np.zeros(6)
        self._twist = np.zeros(6)
        self._out = np.zeros(OUTPUT_SIZE)

    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self.start_time = float(start_time)
        self.request_setup()

    def setup(self) -> None:
        self.contact = plane_contact(self.values)
        self.push_schedule = push_schedule(self.values)
        self._packed = pack(self.contact, self.push_schedule)
        self.time = self.start_time
        self._write()

    def step(self, t: float, h: float) -> None:
        self.time = t + h
        self._write()

    def feedthrough(self) -> None:
        self._write()

    def _write(self) -> None:
        r, pose, twist = self.reals, self._pose, self._twist
        pose[:] = r[_POSE]
        twist[:] = r[_TWIST]
        out = environment_outputs(self._packed, self.time, pose, twist, self._out)
        r[_WRENCH] = out[WRENCH:WRENCH + 6]
        r[_SCALARS] = out[_SCALAR_ENTRIES]
