"""Setpoint FMU: the desired pose and twist (fmus.controllers.setpoint) as FMU outputs."""

from __future__ import annotations

from typing import Any

from fmus.common.slave import TableSlave
from fmus.controllers.setpoint import SetpointParameters, setpoint
from fmus.controllers.tables import AXES, DESIRED_POSE, DESIRED_TWIST, SETPOINT_VARIABLES


class Setpoint(TableSlave):
    """Step, smooth point-to-point or sine reference; outputs after doStep(t, h) are those of t + h."""

    VARIABLES = SETPOINT_VARIABLES
    description = "Desired pose and twist of the Stewart platform's top member"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.start_time = 0.0
        self.params: SetpointParameters | None = None

    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self.start_time = float(start_time)
        self._dirty = True

    def setup(self) -> None:
        v = self.values
        self.params = SetpointParameters(
            profile=int(v["profile"]),
            pose_0=tuple(float(v[f"{a}_0"]) for a in AXES),
            pose_1=tuple(float(v[f"{a}_1"]) for a in AXES),
            t_start=float(v["t_start"]),
            duration=float(v["duration"]),
            amplitude=tuple(float(v[f"amplitude_{a}"]) for a in AXES),
            frequency=tuple(float(v[f"frequency_{a}"]) for a in AXES),
            phase=tuple(float(v[f"phase_{a}"]) for a in AXES),
        )
        self._write(self.start_time)

    def step(self, t: float, h: float) -> None:
        self._write(t + h)

    def _write(self, t: float) -> None:
        pose, twist = setpoint(self.params, t)
        for name, value in zip(DESIRED_POSE + DESIRED_TWIST, (*pose, *twist), strict=True):
            self.values[name] = float(value)
