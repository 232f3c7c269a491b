"""RateController reference: eq. (9) by the readable numpy kinematics.

A desired sine on z and alpha against measured limb lengths and rates that lag it (the plant's
response replaced by a fixed sequence). L_d by `fmus.common.kinematics.inverse_kinematics`,
Ldot_d = H^T twist_d with `jacobian_from_limbs` (the numpy reference beside the controller kernels),
and i = clip(-kp (L - L_d) - kv (Ldot - Ldot_d)) written out. Tolerance: round-off of two
formulations of the same kinematics (1e-12 m, m/s; 1e-12 A).
"""

from __future__ import annotations

import math

import numpy as np

from fmus.common.kinematics import Geometry, inverse_kinematics, jacobian_from_limbs
from fmus.common.vocabulary import (
    DESIRED,
    DESIRED_LIMB_LENGTH,
    DESIRED_LIMB_RATE,
    DESIRED_POSE,
    DESIRED_TWIST,
    LIMB_LENGTH,
    LIMB_RATE,
    N_LIMBS,
    VALVE_CURRENT,
    limb_names,
)
from fmus.controllers.inputs_table import NOMINAL_LENGTHS, NOMINAL_POSE
from fmus.reference.case import Case

KP, KV, RATED = 0.2, 0.05, 0.004 # A/m, A.s/m, A: kv > 0 and a low rating, so both terms and the clip act
AMPLITUDE, FREQUENCY = np.array([0, 0, 0.01, 0.05, 0, 0]), 2.0  # m, rad; Hz


def _desired(t: float) -> tuple[np.ndarray, np.ndarray]:
    w = 2 * math.pi * FREQUENCY
    return (np.array(NOMINAL_POSE) + AMPLITUDE * math.sin(w * t),
            AMPLITUDE * w * math.cos(w * t))  # small angles: Euler rates ~ omega for alpha alone


def _inputs(t: float) -> dict[str, float]:
    pose_d, twist_d = _desired(t)
    lag = 0.02  # s: the measured limbs follow the desired ones 20 ms late
    L = inverse_kinematics(Geometry.reference(), _desired(max(t - lag, 0.0))[0]).length
    Ldot = 0.5 * np.sin(2 * math.pi * 3 * t + np.arange(N_LIMBS)) * 0.01
    values = dict(zip(DESIRED, (*pose_d, *twist_d), strict=True))
    values.update(zip(limb_names(LIMB_LENGTH), L.tolist(), strict=True))
    values.update(zip(limb_names(LIMB_RATE), Ldot.tolist(), strict=True))
    return values


CASE = Case(
    model="RateController",
    h=1e-3,
    n_steps=500,
    parameters={"kp": KP, "kv": KV, "rated_current": RATED},
    inputs=_inputs,
    tolerance={**{n: 1e-12 for n in limb_names(VALVE_CURRENT)},
               **{n: 1e-12 for n in limb_names(DESIRED_LIMB_LENGTH)},
               **{n: 1e-12 for n in limb_names(DESIRED_LIMB_RATE)}},
)
assert len(NOMINAL_LENGTHS) == N_LIMBS


def outputs(case: Case) -> dict[str, np.ndarray]:
    geometry = Geometry.reference()
    rows = []
    for t in case.time:
        u = _inputs(float(t))  # row k: the law at the inputs of t_k (feed-through)
        pose_d = np.array([u[n] for n in DESIRED_POSE])
        twist_d = np.array([u[n] for n in DESIRED_TWIST])
        kin = inverse_kinematics(geometry, pose_d)
        L_d, Ldot_d = kin.length, jacobian_from_limbs(kin).T @ twist_d
        L = np.array([u[n] for n in limb_names(LIMB_LENGTH)])
        Ldot = np.array([u[n] for n in limb_names(LIMB_RATE)])
        i = np.clip(-KP * (L - L_d) - KV * (Ldot - Ldot_d), -RATED, RATED)
        rows.append(np.concatenate([i, L_d, Ldot_d]))
    data = np.array(rows)
    names = limb_names(VALVE_CURRENT) + limb_names(DESIRED_LIMB_LENGTH) + limb_names(DESIRED_LIMB_RATE)
    return {n: data[:, j] for j, n in enumerate(names)}
