"""The compact rigid-body model's equations, written once: assembly, right-hand side, RK4 loop.

Scalar loops over the six limbs, an explicit 6x6 assembly (the mass matrix is symmetric positive
definite) and the 6x6 solve of `fmus.common.linear6`, because numpy's fixed per-call cost dominates
on 6-element arrays. The functions are `fmus.common.jit.jitable`; `COMPILED` holds their numba entry
points (`rhs`, `advance`, `limb_lengths_and_rates`, `assemble_entry`), `PLAIN` the same functions
as plain Python (numba missing, STEWART_NO_NUMBA=1, or `RigidBodyModel(..., backend="python")`).
The equations are derived in `fmus.platform_dynamics.rigid_body` and checked against the 13-body
Newton-Euler formulation (tests/unit/test_newton_euler.py).

Kernels never raise: they return a status code (`OK`, or one of the failure codes below) and
`RigidBodyModel` raises the ModelError.

The limb kinematics (R, rho, u, L, limb rates) are `fmus.common.limb_kernel`; numba, its
availability and the content-keyed compilation cache come from `fmus.common.jit`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from fmus.common import limb_kernel
from fmus.common.jit import AVAILABLE, default_cache_dir, jitable, stable_cache_jit  # noqa: F401 (re-exported)
from fmus.common.linear6 import solve6

if AVAILABLE:
    from fmus.common.jit import ContentCacheLocator  # noqa: F401 (re-exported)


# ---------------------------------------------------------------- status codes and the packed model
OK = limb_kernel.OK
POSE_NOT_FINITE = limb_kernel.POSE_NOT_FINITE
EULER_SINGULAR = limb_kernel.EULER_SINGULAR
LIMB_TOO_SHORT = limb_kernel.LIMB_TOO_SHORT
SINGULAR_MASS_MATRIX = 4
ACCELERATIONS_NOT_FINITE = 5
STATE_NOT_FINITE = 6

STATUS_TEXT = {
    OK: "ok",
    POSE_NOT_FINITE: "pose is not finite",
    EULER_SINGULAR: "Euler angles singular (|cos beta| below the threshold)",
    LIMB_TOO_SHORT: "a limb is shorter than MIN_LIMB_LENGTH",
    SINGULAR_MASS_MATRIX: "the 6x6 mass matrix is singular (a zero pivot)",
    ACCELERATIONS_NOT_FINITE: "the accelerations are not finite",
    STATE_NOT_FINITE: "the state became non-finite",
}

# layout of the packed model vector (float64)
_MASS, _M_U, _B_U, _J_UA, _G_Z, _IS_CONST, _MLBL, _MUBU, _MIN_L, _EULER_COS = range(10)
_P_BASE = 10  # p_base_joint.T (3, 6), row-major
_Q_TOP = 28  # q_top_joint.T (3, 6), row-major
_J_TOP = 46  # J_top (3, 3), row-major
PACKED_SIZE = 55


def pack_model(
    p_base_joint: np.ndarray,
    q_top_joint: np.ndarray,
    J_top: np.ndarray,
    mass: float,
    m_upper: float,
    b_upper: float,
    J_upper_axial: float,
    g_z: float,
    Is_const: float,
    mlbl: float,
    m_u_b_u: float,
    min_limb_length: float,
    euler_singularity_cos: float,
) -> np.ndarray:
    """Everything the kernels need in one contiguous float64 vector (one argument to unbox)."""
    packed = np.empty(PACKED_SIZE)
    packed[:10] = (mass, m_upper, b_upper, J_upper_axial, g_z, Is_const, mlbl, m_u_b_u,
                   min_limb_length, euler_singularity_cos)
    packed[_P_BASE:_Q_TOP] = np.asarray(p_base_joint, dtype=float).T.ravel()
    packed[_Q_TOP:_J_TOP] = np.asarray(q_top_joint, dtype=float).T.ravel()
    packed[_J_TOP:] = np.asarray(J_top, dtype=float).ravel()
    return packed


# ---------------------------------------------------------------- kernels
@jitable
def _limbs(y, P, R, rho, u, L):  # noqa: ANN001, ANN202
    """R (3,3), rho = R q_i, u (unit limb vectors) as (3,6) and L (6,); status code."""
    return limb_kernel.limbs(y, P[_P_BASE:_Q_TOP], P[_Q_TOP:_J_TOP], P[_MIN_L], P[_EULER_COS],
                             R, rho, u, L)


@jitable
def assemble(y, forces, wrench, P, M, b):  # noqa: ANN001, ANN201
    """The mass matrix M (6,6) and right-hand side b (6,) of M [a; alpha] = b at y = [pose; twist]
    under the actuator forces (6,) and the external wrench [f_ext; m_ext] (6,); status code."""
    R = np.empty((3, 3))
    rho = np.empty((3, 6))
    u = np.empty((3, 6))
    L = np.empty(6)
    status = _limbs(y, P, R, rho, u, L)
    if status != OK:
        return status
    mass, m_u, b_u, J_ua, g_z = P[_MASS], P[_M_U], P[_B_U], P[_J_UA], P[_G_Z]
    Is_const, mlbl, m_u_b_u = P[_IS_CONST], P[_MLBL], P[_MUBU]
    v0, v1, v2 = y[6], y[7], y[8]
    w0, w1, w2 = y[9], y[10], y[11]
    w_dot_v = w0 * v0 + w1 * v1 + w2 * v2  # omega.sdot = omega.v
    for j in range(6):
        for k in range(6):
            M[j, k] = 0.0
    sumA = 0.0
    trace = 0.0  # sum A |rho|^2
    a0 = a1 = a2 = 0.0  # sum A rho
    fs0 = fs1 = fs2 = 0.0  # sum f
    m0 = m1 = m2 = 0.0  # sum rho x f
    t0 = t1 = t2 = 0.0  # sum (omega.udot) u
    for i in range(6):
        r0, r1, r2 = rho[0, i], rho[1, i], rho[2, i]
        u0, u1, u2 = u[0, i], u[1, i], u[2, i]
        Li = L[i]
        # top joint velocity sdot = omega x rho + v and centripetal omega x (omega x rho)
        wr0 = w1 * r2 - w2 * r1
        wr1 = w2 * r0 - w0 * r2
        wr2 = w0 * r1 - w1 * r0
        s0, s1, s2 = wr0 + v0, wr1 + v1, wr2 + v2
        c0 = w1 * wr2 - w2 * wr1
        c1 = w2 * wr0 - w0 * wr2
        c2 = w0 * wr1 - w1 * wr0
        # u x sdot and h = rho x u (lower half of the H column). The H column is written here inline
        # (not `limb_kernel.jacobian`) on purpose: the assembly consumes it limb by limb in this loop,
        # so no 6x6 H is stored, and the operation order is the one the co-simulation CSVs were made with
        x0 = u1 * s2 - u2 * s1
        x1 = u2 * s0 - u0 * s2
        x2 = u0 * s1 - u1 * s0
        h3 = r1 * u2 - r2 * u1
        h4 = r2 * u0 - r0 * u2
        h5 = r0 * u1 - r1 * u0
        Ldot = u0 * s0 + u1 * s1 + u2 * s2
        u_c = u0 * c0 + u1 * c1 + u2 * c2
        s_s = s0 * s0 + s1 * s1 + s2 * s2
        sig = w0 * u0 + w1 * u1 + w2 * u2
        invL = 1.0 / Li
        udot2 = (s_s - Ldot * Ldot) * invL * invL
        e = Li - b_u
        Is = Is_const + m_u * e * e
        A = Is * invL * invL
        beta = m_u - A
        mgrav = (mlbl + m_u * e) * invL
        gu = g_z * u2
        cf = 2.0 * (m_u * e - Is * invL) * Ldot * invL  # coefficient of udot
        axial = m_u_b_u * udot2 - forces[i] - m_u * gu + mgrav * gu + beta * u_c
        c_sdot = cf * invL
        c_u = axial - cf * invL * Ldot
        c_uxs = -J_ua * sig * invL * invL
        wdu = (w_dot_v - Ldot * sig) * invL
        # f = K a_s-part + k: c_sdot sdot + c_u u + c_uxs (u x sdot) + A c - mgrav g_z e_z
        f0 = c_sdot * s0 + c_u * u0 + c_uxs * x0 + A * c0
        f1 = c_sdot * s1 + c_u * u1 + c_uxs * x1 + A * c1
        f2 = c_sdot * s2 + c_u * u2 + c_uxs * x2 + A * c2 - mgrav * g_z
        fs0 += f0
        fs1 += f1
        fs2 += f2
        m0 += r1 * f2 - r2 * f1
        m1 += r2 * f0 - r0 * f2
        m2 += r0 * f1 - r1 * f0
        t0 += u0 * wdu
        t1 += u1 * wdu
        t2 += u2 * wdu
        sumA += A
        trace += A * (r0 * r0 + r1 * r1 + r2 * r2)
        a0 += A * r0
        a1 += A * r1
        a2 += A * r2
        # H diag(beta) H^T, lower triangle; -sum A rho rho^T and J_ua sum u u^T in the lower block
        h = (u0, u1, u2, h3, h4, h5)
        for j in range(6):
            bj = beta * h[j]
            for k in range(j + 1):
                M[j, k] += bj * h[k]
        rr = (r0, r1, r2)
        uu = (u0, u1, u2)
        for j in range(3):
            for k in range(j + 1):
                M[3 + j, 3 + k] += J_ua * uu[j] * uu[k] - A * rr[j] * rr[k]
    # R J_top R^T (lower triangle) and J omega
    RJ = np.empty((3, 3))
    for j in range(3):
        for k in range(3):
            RJ[j, k] = (R[j, 0] * P[_J_TOP + k] + R[j, 1] * P[_J_TOP + 3 + k]
                        + R[j, 2] * P[_J_TOP + 6 + k])
    Jb = np.empty((3, 3))
    for j in range(3):
        for k in range(3):
            Jb[j, k] = RJ[j, 0] * R[k, 0] + RJ[j, 1] * R[k, 1] + RJ[j, 2] * R[k, 2]
    Jw0 = Jb[0, 0] * w0 + Jb[0, 1] * w1 + Jb[0, 2] * w2
    Jw1 = Jb[1, 0] * w0 + Jb[1, 1] * w1 + Jb[1, 2] * w2
    Jw2 = Jb[2, 0] * w0 + Jb[2, 1] * w1 + Jb[2, 2] * w2
    for j in range(3):
        for k in range(j + 1):
            M[3 + j, 3 + k] += Jb[j, k]
        M[3 + j, 3 + j] += trace
        M[j, j] += mass + sumA
    # lower-left block sum rho^ K = skew(sum A rho) (+ the beta part already in H diag(beta) H^T)
    M[4, 0] += a2
    M[5, 0] -= a1
    M[3, 1] -= a2
    M[5, 1] += a0
    M[3, 2] += a1
    M[4, 2] -= a0
    for j in range(6):  # the upper triangle by symmetry
        for k in range(j):
            M[k, j] = M[j, k]
    b[0] = -fs0 + wrench[0]
    b[1] = -fs1 + wrench[1]
    b[2] = -fs2 + mass * g_z + wrench[2]
    b[3] = -(w1 * Jw2 - w2 * Jw1) - m0 - J_ua * t0 + wrench[3]
    b[4] = -(w2 * Jw0 - w0 * Jw2) - m1 - J_ua * t1 + wrench[4]
    b[5] = -(w0 * Jw1 - w1 * Jw0) - m2 - J_ua * t2 + wrench[5]
    return OK


@jitable
def state_rates(y, forces, wrench, P, out):  # noqa: ANN001, ANN201
    """dy/dt (12,) of y = [pose; twist] into `out` under the actuator forces (6,) and the external
    wrench [f_ext; m_ext] (6,): the Euler rates from omega and [a; alpha] = M^-1 b; status code."""
    M = np.empty((6, 6))
    b = np.empty(6)
    status = assemble(y, forces, wrench, P, M, b)
    if status != OK:
        return status
    w0, w1, w2 = y[9], y[10], y[11]
    acc = np.empty(6)
    if not solve6(M, b, acc):
        return SINGULAR_MASS_MATRIX
    for k in range(6):
        if not math.isfinite(acc[k]):
            return ACCELERATIONS_NOT_FINITE
    # pose rates: v and the Z-Y-X Euler rates from omega (kinematics.euler_rates_from_omega)
    cb = math.cos(y[4])
    sb = math.sin(y[4])
    cg, sg = math.cos(y[5]), math.sin(y[5])
    alpha_dot = (cg * w0 + sg * w1) / cb
    out[0] = y[6]
    out[1] = y[7]
    out[2] = y[8]
    out[3] = alpha_dot
    out[4] = -sg * w0 + cg * w1
    out[5] = w2 + sb * alpha_dot
    for k in range(6):
        out[6 + k] = acc[k]
    return OK


@jitable
def limb_outputs(y, P, out):  # noqa: ANN001, ANN201
    """L (6,) into out[:6] and Ldot = H^T twist into out[6:12]; status code."""
    return limb_kernel.limb_lengths_and_rates(y, P[_P_BASE:_Q_TOP], P[_Q_TOP:_J_TOP], P[_MIN_L],
                                         P[_EULER_COS], out)


@jitable
def rk4(y0, forces, wrench, dt, n, P, out):  # noqa: ANN001, ANN201
    """n classical RK4 steps of dt with constant forces and external wrench.

    out (24,): the final state [pose; twist] (12) then L (6) and Ldot (6) there. Status code; on
    failure `out` is unspecified.
    """
    y = np.empty(12)
    for k in range(12):
        y[k] = y0[k]
    k1 = np.empty(12)
    k2 = np.empty(12)
    k3 = np.empty(12)
    k4 = np.empty(12)
    tmp = np.empty(12)
    half = 0.5 * dt
    sixth = dt / 6.0
    for _ in range(n):
        status = state_rates(y, forces, wrench, P, k1)
        if status != OK:
            return status
        for k in range(12):
            tmp[k] = y[k] + half * k1[k]
        status = state_rates(tmp, forces, wrench, P, k2)
        if status != OK:
            return status
        for k in range(12):
            tmp[k] = y[k] + half * k2[k]
        status = state_rates(tmp, forces, wrench, P, k3)
        if status != OK:
            return status
        for k in range(12):
            tmp[k] = y[k] + dt * k3[k]
        status = state_rates(tmp, forces, wrench, P, k4)
        if status != OK:
            return status
        for k in range(12):
            y[k] = y[k] + sixth * (k1[k] + 2.0 * (k2[k] + k3[k]) + k4[k])
    for k in range(12):
        if not math.isfinite(y[k]):
            return STATE_NOT_FINITE
        out[k] = y[k]
    lr = np.empty(12)
    status = limb_outputs(y, P, lr)
    if status != OK:
        return status
    for k in range(12):
        out[12 + k] = lr[k]
    return OK


class Entries(NamedTuple):
    """The model's entry points: compiled (`COMPILED`, numba) or the same source as plain Python
    (`PLAIN`)."""

    assemble: Callable
    rhs: Callable
    advance: Callable
    limb_lengths_and_rates: Callable


rhs = stable_cache_jit(state_rates)
advance = stable_cache_jit(rk4)
limb_lengths_and_rates = stable_cache_jit(limb_outputs)
assemble_entry = stable_cache_jit(assemble)
COMPILED = Entries(assemble_entry, rhs, advance, limb_lengths_and_rates)
PLAIN = Entries(assemble, state_rates, rk4, limb_outputs)
