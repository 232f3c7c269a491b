"""Environment reference: a tool point pressed into a ceiling while sliding, and a push, by hand.

The top member rises into a horizontal ceiling 1 mm above its tool point at rest, rolls a little and
slides along x; a 200 N push along z from 0.10 s (10 ms edges, 60 ms long). For a horizontal plane
with normal -e_z the contact is written out component by component: penetration = z_tool - z_plane,
normal force = max(0, k delta + c delta_dot), friction -mu F_n v_t / sqrt(|v_t|^2 + v_slip^2) with
v_t the (x, y) velocity of the tool point, moment r x F, push by np.interp through the trapezoid's
corners (not `contact.py`'s vector formula and min()). Tolerance: round-off (1e-9 N, N.m, m).
"""

from __future__ import annotations

import math

import numpy as np

from fmus.common.vocabulary import ENVIRONMENT_WRENCH, POSE, TWIST
from fmus.reference.case import Case

Z0, TOOL, GAP = 1.4, 0.1, 0.001  # m
K, C, MU, V_SLIP = 1.0e7, 2.0e4, 0.3, 1.0e-3
PUSH, PUSH_START, PUSH_DURATION, PUSH_RISE = 200.0, 0.10, 0.06, 0.01


def _state(t: float) -> tuple[np.ndarray, np.ndarray]:
    w = 2 * math.pi * 5
    z, vz = Z0 + 0.002 * math.sin(w * t), 0.002 * w * math.cos(w * t)
    alpha, walpha = 0.01 * math.sin(w * t), 0.01 * w * math.cos(w * t)
    return np.array([0.05 * t, 0.0, z, alpha, 0.0, 0.0]), np.array([0.05, 0.0, vz, walpha, 0.0, 0.0])


def _inputs(t: float) -> dict[str, float]:
    pose, twist = _state(t)
    return dict(zip(POSE + TWIST, (*pose, *twist), strict=True))


_OUTPUTS = (*ENVIRONMENT_WRENCH, "penetration", "normal_force", "friction_force", "push")
CASE = Case(
    model="Environment",
    h=1e-3,
    n_steps=200,
    parameters={"plane_z": Z0 + TOOL + GAP, "stiffness": K, "damping": C, "friction": MU, "v_slip": V_SLIP,
                "push_force": PUSH, "push_start": PUSH_START, "push_duration": PUSH_DURATION,
                "push_rise": PUSH_RISE},
    inputs=_inputs,
    tolerance={n: 1e-9 for n in _OUTPUTS},
)


def _row(t: float) -> list[float]:
    pose, twist = _state(t)
    alpha = pose[3]
    # tool point r = Rx(alpha) (0, 0, TOOL): only a roll here
    r = np.array([0.0, -math.sin(alpha) * TOOL, math.cos(alpha) * TOOL])
    omega = twist[3:]
    sdot = twist[:3] + np.array([omega[1] * r[2] - omega[2] * r[1], omega[2] * r[0] - omega[0] * r[2],
                                 omega[0] * r[1] - omega[1] * r[0]])
    delta = pose[2] + r[2] - (Z0 + TOOL + GAP)
    delta_dot = sdot[2]
    Fn = max(0.0, K * delta + C * delta_dot) if delta > 0 else 0.0
    vt = np.array([sdot[0], sdot[1], 0.0])
    Ft = -MU * Fn * vt / math.sqrt(vt[0] ** 2 + vt[1] ** 2 + V_SLIP**2)
    F = np.array([0.0, 0.0, -Fn]) + Ft
    M = np.cross(r, F)
    corners = (PUSH_START, PUSH_START + PUSH_RISE, PUSH_START + PUSH_DURATION - PUSH_RISE,
               PUSH_START + PUSH_DURATION)
    push = PUSH * float(np.interp(t, corners, (0.0, 1.0, 1.0, 0.0)))
    return [F[0], F[1], F[2] + push, *M, delta, Fn, float(np.linalg.norm(Ft)), push]


def outputs(case: Case) -> dict[str, np.ndarray]:
    data = np.array([_row(float(t)) for t in case.time])
    return {n: data[:, j] for j, n in enumerate(_OUTPUTS)}
