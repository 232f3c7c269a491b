"""Setpoint reference: a smooth point-to-point move of z, alpha and gamma, by the closed form.

The quintic s = 10 tau^3 - 15 tau^4 + 6 tau^5 and its derivative written out here, and the angular
velocity of the Z-Y-X Euler rates written as the sum of the three elementary rotations' axes
(omega = gamma_dot e_z + beta_dot Rz(gamma) e_y + alpha_dot Rz(gamma) Ry(beta) e_x), not the model's
`omega_from_euler_rates` matrix. Tolerance: round-off only (1e-12 m, rad, m/s, rad/s).
"""

from __future__ import annotations

import numpy as np

from fmus.common.vocabulary import DESIRED_POSE, DESIRED_TWIST, POSE
from fmus.reference.case import Case

POSE_0 = (0.0, 0.0, 1.4, 0.0, 0.0, 0.0)
POSE_1 = (0.0, 0.0, 1.402, 0.02, 0.0, -0.03)
T_START, DURATION = 0.05, 0.2

CASE = Case(
    model="Setpoint",
    h=1e-3,
    n_steps=300,
    parameters={
        "profile": 1,
        "t_start": T_START,
        "duration": DURATION,
        **{f"{a}_0": v for a, v in zip(POSE, POSE_0, strict=True)},
        **{f"{a}_1": v for a, v in zip(POSE, POSE_1, strict=True)},
    },
    tolerance={n: 1e-12 for n in DESIRED_POSE + DESIRED_TWIST},
)


def outputs(case: Case) -> dict[str, np.ndarray]:
    tau = np.clip((case.time - T_START) / DURATION, 0.0, 1.0)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / DURATION
    p0, p1 = np.array(POSE_0), np.array(POSE_1)
    pose = p0 + np.outer(s, p1 - p0)
    rates = np.outer(ds, p1 - p0)
    alpha_dot, beta_dot, gamma_dot = rates[:, 3], rates[:, 4], rates[:, 5]
    beta, gamma = pose[:, 4], pose[:, 5]
    omega = (
        np.stack([0 * gamma, 0 * gamma, gamma_dot], axis=1)
        + beta_dot[:, None] * np.stack([-np.sin(gamma), np.cos(gamma), 0 * gamma], axis=1)
        + alpha_dot[:, None]
        * np.stack([np.cos(gamma) * np.cos(beta), np.sin(gamma) * np.cos(beta), -np.sin(beta)], axis=1)
    )
    twist = np.concatenate([rates[:, :3], omega], axis=1)
    out = {n: pose[:, k] for k, n in enumerate(DESIRED_POSE)}
    out.update({n: twist[:, k] for k, n in enumerate(DESIRED_TWIST)})
    return out
