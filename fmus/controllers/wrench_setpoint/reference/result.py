"""WrenchSetpoint reference: a held force and moment ramped up and down, by the closed form.

The trapezoid written as a piecewise-linear interpolation (np.interp through its four corners), not
the model's min() formula. Tolerance: round-off only (1e-9 N, N.m on ~1e3 N).
"""

from __future__ import annotations

import numpy as np

from fmus.common.vocabulary import COMMANDED_WRENCH
from fmus.reference.case import Case

HOLD = (200.0, -100.0, 1500.0, 10.0, -40.0, 5.0)  # N, N.m
T_START, DURATION, RAMP = 0.05, 0.2, 0.04

CASE = Case(
    model="WrenchSetpoint",
    h=1e-3,
    n_steps=300,
    parameters={"t_start": T_START, "duration": DURATION, "ramp": RAMP,
                **{f"{n}_hold": v for n, v in zip(COMMANDED_WRENCH, HOLD, strict=True)}},
    tolerance={n: 1e-9 for n in COMMANDED_WRENCH},
)


def outputs(case: Case) -> dict[str, np.ndarray]:
    corners = (T_START, T_START + RAMP, T_START + DURATION - RAMP, T_START + DURATION)
    shape = np.interp(case.time, corners, (0.0, 1.0, 1.0, 0.0))
    return {n: hold * shape for n, hold in zip(COMMANDED_WRENCH, HOLD, strict=True)}
