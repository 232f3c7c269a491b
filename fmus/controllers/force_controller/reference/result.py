"""ForceController reference: eqs. (10)-(11) by the readable numpy/scipy formulation.

A desired step of z and alpha against a measured pose that moves towards it, measured limb forces
that lag the desired ones, and z under force control (force_mode_z) with a commanded force. The
orientation error is scipy's rotation vector of R R_d^T (not the kernels' scalar log map), H is
`fmus.common.kinematics.jacobian_H` (numpy), F_des = solve(H, w), cond by np.linalg.cond.
Tolerance: the spool commands are kf = 1.7e-7 m/N times forces of ~1e5 N computed by two
formulations (relative round-off ~1e-13 of the 1e7 N/m x 1e-3 m terms): 1e-12 m on xs, 1e-6 N on
F_des, 1e-9 on cond_H.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from fmus.common.kinematics import Geometry, jacobian_H, rotation_matrix
from fmus.common.vocabulary import (
    COMMANDED_WRENCH,
    DESIRED,
    DESIRED_LIMB_FORCE,
    LIMB_LENGTH,
    LIMB_RATE,
    MEASURED_FORCE,
    N_LIMBS,
    POSE,
    SPOOL_COMMAND,
    STATE,
    TWIST,
    limb_names,
)
from fmus.controllers.force_controller.table import DEFAULT_FORCE_GAINS as G
from fmus.controllers.inputs_table import NOMINAL_LENGTHS, NOMINAL_POSE
from fmus.reference.case import Case

STEP = np.array([0.0, 0.0, 0.002, 0.01, 0.0, 0.0])  # m, rad at t = 0.01 s
F_Z = 2.0e4  # N: the commanded force on z (force_mode_z)
F_HOLD = 7.0e3  # N: the measured limb forces' mean level


def _inputs(t: float) -> dict[str, float]:
    pose_d = np.array(NOMINAL_POSE) + (STEP if t >= 0.01 else 0.0)
    follow = 1.0 - math.exp(-max(t - 0.01, 0.0) / 0.02)  # the measured pose follows with 20 ms
    pose = np.array(NOMINAL_POSE) + STEP * follow + 1e-4 * np.sin(40 * t + np.arange(6))
    twist = STEP / 0.02 * (1.0 - follow) * (t >= 0.01) + 1e-3 * np.cos(40 * t + np.arange(6))
    F_meas = F_HOLD + 2.0e3 * np.sin(2 * math.pi * 5 * t + np.arange(N_LIMBS))
    values = dict(zip(DESIRED, (*pose_d, *np.zeros(6)), strict=True))
    values.update(zip(STATE, (*pose, *twist), strict=True))
    values.update(zip(limb_names(MEASURED_FORCE), F_meas.tolist(), strict=True))
    values.update(zip(limb_names(LIMB_LENGTH), NOMINAL_LENGTHS, strict=True))
    values.update(zip(limb_names(LIMB_RATE), (0.0,) * N_LIMBS, strict=True))
    values.update(zip(COMMANDED_WRENCH, (0.0, 0.0, F_Z if t >= 0.05 else 0.0, 0.0, 0.0, 0.0), strict=True))
    return values


_OUTPUTS = (limb_names(SPOOL_COMMAND) + limb_names(DESIRED_LIMB_FORCE) + ("cond_H",)
            + tuple(f"ff_{a}" for a in POSE))
CASE = Case(
    model="ForceController",
    h=1e-3,
    n_steps=150,
    parameters={"force_mode_z": True},
    inputs=_inputs,
    tolerance={**{n: 1e-12 for n in limb_names(SPOOL_COMMAND)},
               **{n: 1e-6 for n in limb_names(DESIRED_LIMB_FORCE)},
               "cond_H": 1e-9, **{f"ff_{a}": 0.0 for a in POSE}},
)


def _law(u: dict[str, float]) -> np.ndarray:
    pose = np.array([u[n] for n in POSE])
    twist = np.array([u[n] for n in TWIST])
    pose_d = np.array([u[n] for n in DESIRED[:6]])
    twist_d = np.array([u[n] for n in DESIRED[6:]])
    R, R_d = rotation_matrix(*pose[3:]), rotation_matrix(*pose_d[3:])
    e = np.concatenate([pose[:3] - pose_d[:3], Rotation.from_matrix(R @ R_d.T).as_rotvec()])
    w = -np.array(G.Kp) * e - np.array(G.Kv) * (twist - twist_d)
    w[2] = u["f_d_z"] - G.Kv[2] * (twist[2] - twist_d[2])  # force mode on z: the command replaces -Kp e
    H = jacobian_H(Geometry.reference(), pose)
    F_des = np.linalg.solve(H, w)
    F_meas = np.array([u[n] for n in limb_names(MEASURED_FORCE)])
    xs = np.clip(G.kf * (F_des - F_meas), -G.xs_max, G.xs_max)
    return np.concatenate([xs, F_des, [np.linalg.cond(H)], np.zeros(6)])


def outputs(case: Case) -> dict[str, np.ndarray]:
    data = np.array([_law(case.inputs(float(t))) for t in case.time])  # row k: the law at the inputs of t_k
    return {n: data[:, j] for j, n in enumerate(_OUTPUTS)}
