"""PlatformDynamics reference: the 13-body Newton-Euler formulation integrated by scipy at tight
tolerance.

Start at rest at the nominal pose with the holding forces, at 0.05 s limbs 1 and 2 get 10 % more
force, at 0.12 s an external force and moment act on the top member. The dynamics are those of
`newton_euler.accelerations` (the 150x150 KKT system of all 13 bodies, not the FMU's compact 6x6
form), integrated by DOP853 (rtol 1e-12, atol 1e-13) between the input changes; the holding forces
solve `accelerations(F) = 0` (linear in F, six evaluations). The kinematic outputs L and Ldot use
`fmus.common.kinematics` (shared by both formulations).

Tolerance: the FMU integrates with RK4 at h_internal = 1 ms (global error O(h^4)); the motion here
is smooth (constant forces, no stiffness), and the measured largest differences are 4e-13 m, rad
and 7e-13 m/s, rad/s, 1.5e-10 N on the holding forces (round-off of two 6x6 solves on ~1e4 N).
Stated: 1e-10 m, rad; 1e-9 m/s, rad/s; 1e-8 N: above round-off and RK4's error, far below the
2 mm the platform moves.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from fmus.common.kinematics import Geometry, euler_rates_from_omega, inverse_kinematics, jacobian_H
from fmus.common.parameters import REFERENCE
from fmus.common.vocabulary import (
    EXTERNAL_WRENCH,
    HOLDING_FORCE,
    LIMB_FORCE,
    LIMB_LENGTH,
    LIMB_RATE,
    POSE,
    TWIST,
    limb_names,
)
from fmus.platform_dynamics.reference import newton_euler
from fmus.platform_dynamics.rigid_body import RigidBodyParameters
from fmus.reference.case import Case

GEOMETRY = Geometry.reference()
PARAMS = RigidBodyParameters.from_platform(REFERENCE)
NOMINAL = np.array(REFERENCE.nominal_pose, dtype=float)
T_FORCE, T_WRENCH = 0.05, 0.12
WRENCH = np.array([300.0, 0.0, -200.0, 0.0, 50.0, 20.0])  # N, N.m


def holding_forces(pose: np.ndarray) -> np.ndarray:
    """F with zero acceleration at rest at `pose`: a(F) = a(0) + A F, A column by column."""
    a0 = newton_euler.accelerations(GEOMETRY, PARAMS, pose, np.zeros(6), np.zeros(6))
    A = np.column_stack([newton_euler.accelerations(GEOMETRY, PARAMS, pose, np.zeros(6), e) - a0
                         for e in np.eye(6)])
    return np.linalg.solve(A, -a0)


F_HOLD = holding_forces(NOMINAL)


def _inputs(t: float) -> dict[str, float]:
    F = F_HOLD * (np.array([1.1, 1.1, 1, 1, 1, 1]) if t >= T_FORCE else 1.0)
    w = WRENCH if t >= T_WRENCH else np.zeros(6)
    return {**dict(zip(limb_names(LIMB_FORCE), F.tolist(), strict=True)),
            **dict(zip(EXTERNAL_WRENCH, w.tolist(), strict=True))}


CASE = Case(
    model="PlatformDynamics",
    h=1e-3,
    n_steps=200,
    inputs=_inputs,
    tolerance={**{n: 1e-10 for n in POSE}, **{n: 1e-9 for n in TWIST},
               **{n: 1e-10 for n in limb_names(LIMB_LENGTH)},
               **{n: 1e-9 for n in limb_names(LIMB_RATE)}, **{n: 1e-8 for n in limb_names(HOLDING_FORCE)}},
)


def _rhs(_t: float, y: np.ndarray, F: np.ndarray, w: np.ndarray) -> np.ndarray:
    acc = newton_euler.accelerations(GEOMETRY, PARAMS, y[:6], y[6:], F, wrench=w)
    return np.concatenate([y[6:9], euler_rates_from_omega(y[3:6], y[9:12]), acc])


def outputs(case: Case) -> dict[str, np.ndarray]:
    t = case.time
    y = np.concatenate([NOMINAL, np.zeros(6)])
    states = [y]
    edges = [i for i in range(1, len(t)) if case.inputs(float(t[i])) != case.inputs(float(t[i - 1]))]
    bounds = [0, *edges, len(t) - 1]
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        u = case.inputs(float(t[a]))
        F = np.array([u[n] for n in limb_names(LIMB_FORCE)])
        w = np.array([u[n] for n in EXTERNAL_WRENCH])
        sol = solve_ivp(_rhs, (t[a], t[b]), y, method="DOP853", t_eval=t[a + 1:b + 1], rtol=1e-12, atol=1e-13,
                        args=(F, w))
        states += list(sol.y.T)
        y = sol.y[:, -1]
    S = np.array(states)
    L = np.array([inverse_kinematics(GEOMETRY, s[:6]).length for s in S])
    Ldot = np.array([jacobian_H(GEOMETRY, s[:6]).T @ s[6:] for s in S])
    out = {n: S[:, k] for k, n in enumerate(POSE + TWIST)}
    out.update({n: L[:, k] for k, n in enumerate(limb_names(LIMB_LENGTH))})
    out.update({n: Ldot[:, k] for k, n in enumerate(limb_names(LIMB_RATE))})
    out.update({n: np.full(len(t), F_HOLD[k]) for k, n in enumerate(limb_names(HOLDING_FORCE))})
    return out
