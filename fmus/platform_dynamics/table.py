"""Declared variables of the PlatformDynamics FMU (no FMI imports) and their model mapping."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from fmus.common.errors import ModelError
from fmus.common.geometry_table import GEOMETRY_VARIABLES
from fmus.common.parameters import REFERENCE
from fmus.common.variables import Variable, vector
from fmus.common.vocabulary import (
    EXTERNAL_WRENCH,
    HOLDING_FORCE,
    LIMB_FORCE,
    LIMB_LENGTH,
    LIMB_RATE,
    N_LIMBS,
    POSE,
    POSE_UNITS,
    TOP_MASS,
    TWIST,
    TWIST_UNITS,
    WRENCH_UNITS,
    limb_names,
)
from fmus.platform_dynamics.rigid_body import RigidBodyParameters

_T = REFERENCE.top
_L = REFERENCE.limb

#: Default internal integration step (s): one RK4 sub-step per 1 ms communication step.
H_INTERNAL = 1e-3

POSE0 = tuple(f"{a}0" for a in POSE)  # the initial-pose parameters

VARIABLES: tuple[Variable, ...] = (
    # geometry: the joint circles that generate the joint positions (shared with the controllers)
    *GEOMETRY_VARIABLES,
    Variable(TOP_MASS, "parameter", _T.mass, "kg", "Mass of the top member"),
    Variable("top_Jxx", "parameter", _T.Jxx, "kg.m2", "Top member inertia about its CoM, top frame xx"),
    Variable("top_Jyy", "parameter", _T.Jyy, "kg.m2", "Top member inertia, yy"),
    Variable("top_Jzz", "parameter", _T.Jzz, "kg.m2", "Top member inertia, zz"),
    Variable("top_Jxy", "parameter", _T.Jxy, "kg.m2", "Top member product of inertia Jxy (J[0,1] = -Jxy)"),
    Variable("top_Jxz", "parameter", _T.Jxz, "kg.m2", "Top member product of inertia Jxz (J[0,2] = -Jxz)"),
    Variable("top_Jyz", "parameter", _T.Jyz, "kg.m2", "Top member product of inertia Jyz (J[1,2] = -Jyz)"),
    # limbs (all six identical)
    Variable("m_lower", "parameter", _L.m_lower, "kg", "Mass of a lower limb part (cylinder barrel)"),
    Variable("b_lower", "parameter", _L.b_lower, "m", "Base joint -> lower part CoM distance"),
    Variable("J_lower", "parameter", _L.J_lower, "kg.m2", "Transverse inertia of a lower part, CoM"),
    Variable("m_upper", "parameter", _L.m_upper, "kg", "Mass of an upper limb part (piston and rod)"),
    Variable("b_upper", "parameter", _L.b_upper, "m", "Top joint -> upper part CoM distance"),
    Variable("J_upper", "parameter", _L.J_upper, "kg.m2", "Transverse inertia of an upper part, CoM"),
    Variable("J_upper_axial", "parameter", _L.J_upper_axial, "kg.m2", "Axial inertia of an upper part"),
    Variable("gravity", "parameter", REFERENCE.gravity, "m/s2", "Gravitational acceleration (along -z)"),
    # initial pose (at rest) and integration
    *(
        Variable(n, "parameter", float(v), u, f"Initial pose: {d}")
        for n, v, u, d in zip(
            POSE0,
            REFERENCE.nominal_pose,
            POSE_UNITS,
            ("CoM x", "CoM y", "CoM z", "roll alpha", "pitch beta", "yaw gamma"),
            strict=True,
        )
    ),
    Variable("h_internal", "parameter", H_INTERNAL, "s",
             "Maximum internal RK4 step; a communication step h uses ceil(h/h_internal) equal sub-steps"),
    # inputs
    *vector(LIMB_FORCE, N_LIMBS, "input", 0.0, "N", "Actuator force of limb {i} (positive extends the limb)"),
    *(
        Variable(n, "input", 0.0, u, f"External {'force' if k < 3 else 'moment'} on the top member, "
                 f"base frame {'xyz'[k % 3]}, at its CoM (a contact or a push; 0 = none)")
        for k, (n, u) in enumerate(zip(EXTERNAL_WRENCH, WRENCH_UNITS, strict=True))
    ),
    # outputs (functions of the state only)
    *(
        Variable(n, "output", start, u, d)
        for n, start, u, d in zip(
            POSE + TWIST,
            (*REFERENCE.nominal_pose[:3], 0.0, 0.0, 0.0, *(0.0,) * 6),
            POSE_UNITS + TWIST_UNITS,
            (*(f"Top member CoM {c}, base frame" for c in "xyz"),
             *(f"Z-Y-X Euler angle about {c} ({r})"
               for c, r in zip("xyz", ("roll", "pitch", "yaw"), strict=True)),
             *(f"CoM velocity {c}, base frame" for c in "xyz"),
             *(f"Angular velocity {c}, base frame" for c in "xyz")),
            strict=True,
        )
    ),
    *vector(LIMB_LENGTH, N_LIMBS, "output", 0.0, "m", "Length of limb {i} (base joint -> top joint)"),
    *vector(LIMB_RATE, N_LIMBS, "output", 0.0, "m/s", "Extension rate of limb {i}"),
    *vector(HOLDING_FORCE, N_LIMBS, "output", 0.0, "N",
            "Actuator force of limb {i} that holds the platform at rest at its initial pose (constant; "
            "feeds the actuators' equilibrium start, init_mode 2)"),
)

FORCE_INPUTS = limb_names(LIMB_FORCE)
LENGTH_OUTPUTS = limb_names(LIMB_LENGTH)
RATE_OUTPUTS = limb_names(LIMB_RATE)
HOLD_OUTPUTS = limb_names(HOLDING_FORCE)


def rigid_body_parameters(values: Mapping[str, float]) -> RigidBodyParameters:
    """Masses, inertias and gravity from FMU parameter values (validated by RigidBodyParameters;
    the top member's mass and inertia first, under their FMU names)."""
    v = values
    for name in ("top_mass", "top_Jxx", "top_Jyy", "top_Jzz", "top_Jxy", "top_Jxz", "top_Jyz"):
        if not math.isfinite(v[name]):
            raise ModelError(f"parameter {name} must be a finite number, got {v[name]!r}")
    for name in ("top_mass", "top_Jxx", "top_Jyy", "top_Jzz"):
        if not v[name] > 0.0:
            raise ModelError(f"parameter {name} must be positive, got {v[name]!r}")
    return RigidBodyParameters(
        mass=v["top_mass"],
        J_top=np.array(
            [
                [v["top_Jxx"], -v["top_Jxy"], -v["top_Jxz"]],
                [-v["top_Jxy"], v["top_Jyy"], -v["top_Jyz"]],
                [-v["top_Jxz"], -v["top_Jyz"], v["top_Jzz"]],
            ],
            dtype=float,
        ),
        m_lower=v["m_lower"],
        b_lower=v["b_lower"],
        J_lower=v["J_lower"],
        m_upper=v["m_upper"],
        b_upper=v["b_upper"],
        J_upper=v["J_upper"],
        J_upper_axial=v["J_upper_axial"],
        gravity=v["gravity"],
    )


def initial_pose(values: Mapping[str, float]) -> np.ndarray:
    """The initial pose [x0, y0, z0, alpha0, beta0, gamma0] from FMU parameter values."""
    return np.array([float(values[n]) for n in POSE0])
