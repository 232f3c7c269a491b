"""The limb kinematics, written once: rotation, limb vectors, Jacobian columns and limb rates.

Scalar loops over the six limbs (numpy's fixed per-call cost dominates on 6-element arrays), marked
`fmus.common.jit.jitable`: the platform model, both controllers and the environment compile them into
their kernels where numba is present, and `fmus.common.kinematics` (the numpy-facing API) calls them
through the compiled entry points below (`limb_vectors`, `lengths_and_rates`,
`lengths_and_jacobian`); without numba the same functions run as plain Python.

Conventions (docs/CONVENTIONS.md): pose = [x, y, z, alpha, beta, gamma], R_base_top = Rz(gamma)
Ry(beta) Rx(alpha) (Appendix A), rho_i = R q_i, limb l_i = rho_i - p_i + x, H column i =
[u_i; rho_i x u_i], Ldot = H^T twist. Joint coordinates travel as two flat component-major vectors
``p = p_base_joint.T.ravel()``, ``q = q_top_joint.T.ravel()`` (18,) (`Geometry.limb_layout`), so
``p[6 k + i]`` is component k of base joint i.

The functions never raise: they return a status code (`OK` or one of the failure codes) and the
Python callers raise the usual error (`raise_status`).
"""

from __future__ import annotations

import math

import numpy as np

from fmus.common.errors import KinematicsError
from fmus.common.jit import AVAILABLE, jitable, stable_cache_jit

OK = 0
POSE_NOT_FINITE = 1
EULER_SINGULAR = 2
LIMB_TOO_SHORT = 3

#: Below this limb length (m) the kinematics refuse a pose (the limb direction is undefined).
ZERO_LENGTH = 1e-9


@jitable
def rotation(alpha, beta, gamma, R):  # noqa: ANN001, ANN201
    """R_base_top = Rz(gamma) Ry(beta) Rx(alpha) (Appendix A's matrix) into R (3, 3)."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    cb, sb = math.cos(beta), math.sin(beta)
    cg, sg = math.cos(gamma), math.sin(gamma)
    R[0, 0] = cg * cb
    R[0, 1] = -sg * ca + cg * sb * sa
    R[0, 2] = sg * sa + cg * sb * ca
    R[1, 0] = sg * cb
    R[1, 1] = cg * ca + sg * sb * sa
    R[1, 2] = -cg * sa + sg * sb * ca
    R[2, 0] = -sb
    R[2, 1] = cb * sa
    R[2, 2] = cb * ca


@jitable
def limbs(pose, p, q, min_length, min_cos, R, rho, u, L):  # noqa: ANN001, ANN201
    """R_base_top (3,3), rho = R q_i (3,6), unit limb vectors u (3,6) and lengths L (6,) at `pose`;
    status code (POSE_NOT_FINITE, EULER_SINGULAR when |cos beta| < min_cos, LIMB_TOO_SHORT when a
    length is below min_length)."""
    x0, x1, x2, alpha, beta, gamma = pose[0], pose[1], pose[2], pose[3], pose[4], pose[5]
    if not math.isfinite(x0 + x1 + x2 + alpha + beta + gamma):
        return POSE_NOT_FINITE
    if abs(math.cos(beta)) < min_cos:
        return EULER_SINGULAR
    rotation(alpha, beta, gamma, R)
    for i in range(6):
        q0, q1, q2 = q[i], q[6 + i], q[12 + i]
        r0 = R[0, 0] * q0 + R[0, 1] * q1 + R[0, 2] * q2
        r1 = R[1, 0] * q0 + R[1, 1] * q1 + R[1, 2] * q2
        r2 = R[2, 0] * q0 + R[2, 1] * q1 + R[2, 2] * q2
        rho[0, i], rho[1, i], rho[2, i] = r0, r1, r2
        l0 = r0 - p[i] + x0
        l1 = r1 - p[6 + i] + x1
        l2 = r2 - p[12 + i] + x2
        Li = math.sqrt(l0 * l0 + l1 * l1 + l2 * l2)
        if not Li >= min_length:
            return LIMB_TOO_SHORT
        L[i] = Li
        u[0, i], u[1, i], u[2, i] = l0 / Li, l1 / Li, l2 / Li
    return OK


@jitable
def jacobian(rho, u, H):  # noqa: ANN001, ANN201
    """H (6,6) from rho and u: column i = [u_i; rho_i x u_i]."""
    for i in range(6):
        r0, r1, r2 = rho[0, i], rho[1, i], rho[2, i]
        u0, u1, u2 = u[0, i], u[1, i], u[2, i]
        H[0, i] = u0
        H[1, i] = u1
        H[2, i] = u2
        H[3, i] = r1 * u2 - r2 * u1
        H[4, i] = r2 * u0 - r0 * u2
        H[5, i] = r0 * u1 - r1 * u0


@jitable
def rates(twist, rho, u, Ldot):  # noqa: ANN001, ANN201
    """Ldot (6,) = H^T twist = u_i . (v + omega x rho_i), twist = [v; omega] (6,)."""
    v0, v1, v2, w0, w1, w2 = twist[0], twist[1], twist[2], twist[3], twist[4], twist[5]
    for i in range(6):
        r0, r1, r2 = rho[0, i], rho[1, i], rho[2, i]
        s0 = w1 * r2 - w2 * r1 + v0
        s1 = w2 * r0 - w0 * r2 + v1
        s2 = w0 * r1 - w1 * r0 + v2
        Ldot[i] = u[0, i] * s0 + u[1, i] * s1 + u[2, i] * s2


#: `limbs` as a compiled entry point for Python callers (`kinematics.inverse_kinematics`)
limb_vectors = stable_cache_jit(limbs)


@jitable
def limb_lengths_and_rates(y, p, q, min_length, min_cos, out):  # noqa: ANN001, ANN201
    """L (6,) into out[:6] and Ldot = H^T twist into out[6:12] for y = [pose; twist]; status code."""
    R = np.empty((3, 3))
    rho = np.empty((3, 6))
    u = np.empty((3, 6))
    L = np.empty(6)
    status = limbs(y, p, q, min_length, min_cos, R, rho, u, L)
    if status != OK:
        return status
    Ldot = np.empty(6)
    rates(y[6:12], rho, u, Ldot)
    for i in range(6):
        out[i] = L[i]
        out[6 + i] = Ldot[i]
    return OK


@jitable
def limb_lengths_and_jacobian(pose, p, q, min_length, L, H):  # noqa: ANN001, ANN201
    """L (6,) and H (6,6) at `pose`; status code."""
    R = np.empty((3, 3))
    rho = np.empty((3, 6))
    u = np.empty((3, 6))
    status = limbs(pose, p, q, min_length, 0.0, R, rho, u, L)
    if status == OK:
        jacobian(rho, u, H)
    return status


#: compiled entry points for Python callers
lengths_and_rates = stable_cache_jit(limb_lengths_and_rates)
lengths_and_jacobian = stable_cache_jit(limb_lengths_and_jacobian)


@stable_cache_jit
def limbs_of_poses(poses, p, q, R, u, L, H):  # noqa: ANN001, ANN201
    """`limbs` and `jacobian` at every pose of poses (n, 6) into R (n,3,3), u (n,3,6), L (n,6) and
    H (n,6,6) (the workspace studies' batches); -1, or the index of the first pose that failed."""
    rho = np.empty((3, 6))
    for k in range(poses.shape[0]):
        if limbs(poses[k], p, q, ZERO_LENGTH, 0.0, R[k], rho, u[k], L[k]) != OK:
            return k
        jacobian(rho, u[k], H[k])
    return -1


class LimbKernel:
    """The limb kinematics for one geometry (anything with a `limb_layout`: `kinematics.Geometry`),
    with its flat joint layout. Law objects own one each."""

    def __init__(self, geometry: object) -> None:
        self.geometry = geometry
        self.p, self.q = geometry.limb_layout  # type: ignore[attr-defined]
        self.compiled = AVAILABLE

    def lengths_and_jacobian(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """L (6,) and H (6, 6) at `pose` (KinematicsError for a zero-length limb or a bad pose)."""
        pose = np.asarray(pose, dtype=float)
        L = np.empty(6)
        H = np.empty((6, 6))
        status = lengths_and_jacobian(pose, self.p, self.q, ZERO_LENGTH, L, H)
        if status != OK:
            raise_status(status, pose)
        return L, H

    def jacobian(self, pose: np.ndarray) -> np.ndarray:
        """H (6, 6) at `pose`."""
        return self.lengths_and_jacobian(pose)[1]


def raise_status(status: int, pose: np.ndarray) -> None:
    """The KinematicsError of a failed kernel call."""
    if status == LIMB_TOO_SHORT:
        raise KinematicsError("a limb has zero length: top and base joints coincide")
    if status == POSE_NOT_FINITE:
        raise KinematicsError(f"pose is not finite: {np.asarray(pose).tolist()}")
    raise KinematicsError(f"Euler angles singular at pose {np.asarray(pose).tolist()}")
