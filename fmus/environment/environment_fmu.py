"""Environment FMU: the thin adapter around `fmus.environment.contact` (no physics)."""

from __future__ import annotations

from typing import Any

import numpy as np

from fmus.common.slave import TableSlave
from fmus.common.vocabulary import ENVIRONMENT_WRENCH, POSE, TWIST
from fmus.environment.contact import PlaneContact, Push, environment_wrench
from fmus.environment.table import ENVIRONMENT_VARIABLES, plane_contact, push_schedule

DESCRIPTION = "Compliant plane contact with Coulomb friction and a scheduled push on the top member"


class Environment(TableSlave):
    """Inputs: the top member's pose and twist; outputs: the wrench of contact + push at its CoM.

    The outputs are algebraic in the inputs (direct feed-through); after doStep(t, h) they are those
    of time t + h, recomputed when new inputs are set."""

    VARIABLES = ENVIRONMENT_VARIABLES

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.description = DESCRIPTION
        self.start_time = 0.0
        self.time = 0.0
        self.contact: PlaneContact | None = None
        self.push_schedule: Push | None = None

    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self.start_time = float(start_time)
        self.request_setup()

    def setup(self) -> None:
        self.contact = plane_contact(self.values)
        self.push_schedule = push_schedule(self.values)
        self.time = self.start_time
        self._write()

    def step(self, t: float, h: float) -> None:
        self.time = t + h
        self._write()

    def feedthrough(self) -> None:
        self._write()

    def _write(self) -> None:
        v = self.values
        pose = np.array([v[n] for n in POSE], dtype=float)
        twist = np.array([v[n] for n in TWIST], dtype=float)
        out = environment_wrench(self.contact, self.push_schedule, self.time, pose, twist)
        for name, value in zip(ENVIRONMENT_WRENCH, out.wrench.tolist(), strict=True):
            v[name] = value
        v["penetration"] = out.contact.penetration
        v["normal_force"] = out.contact.normal_force
        v["friction_force"] = float(np.linalg.norm(out.contact.friction))
        v["push"] = float(np.linalg.norm(out.push))
