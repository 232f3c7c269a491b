"""Cheap building blocks of the controller laws (plain math/numpy, no numba, no scipy).

Same quantities as the readable formulations in `fmus.common.kinematics` and scipy's `Rotation`,
written for 6-element problems where numpy's and scipy's fixed per-call cost dominates; they agree to
rounding (tests/unit/test_kernels_controllers.py):

* `limbs_and_jacobian`: limb lengths L and the 6x6 H (column i = [u_i; (R q_i) x u_i]), as
  `inverse_kinematics` + `jacobian_from_limbs`;
* `orientation_error`: rotation vector (log map) of R(euler) R(euler_d)^T, as
  ``Rotation.from_matrix(R_err).as_rotvec()`` (Shepperd's quaternion extraction, then the same
  angle/axis formula and small-angle series as scipy).
"""

from __future__ import annotations

import math

import numpy as np

from fmus.common.errors import ModelError
from fmus.common.kinematics import Geometry, KinematicsError

_ONES3 = np.ones(3)


def rotation_rows(alpha: float, beta: float, gamma: float) -> tuple[float, ...]:
    """R_base_top = Rz(gamma) Ry(beta) Rx(alpha) row-major as nine floats (kinematics.rotation_matrix)."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    cb, sb = math.cos(beta), math.sin(beta)
    cg, sg = math.cos(gamma), math.sin(gamma)
    return (
        cg * cb, -sg * ca + cg * sb * sa, sg * sa + cg * sb * ca,
        sg * cb, cg * ca + sg * sb * sa, -cg * sa + sg * sb * ca,
        -sb, cb * sa, cb * ca,
    )


class LimbGeometry:
    """The joint coordinates of one geometry, laid out for `limbs_and_jacobian`."""

    def __init__(self, geometry: Geometry) -> None:
        self.pT = np.ascontiguousarray(geometry.p_base_joint.T)  # (3, 6)
        self.qT = np.ascontiguousarray(geometry.q_top_joint.T)  # (3, 6)

    def limbs_and_jacobian(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """L (6,) and H (6, 6) at `pose` (KinematicsError for a zero-length limb)."""
        x, y, z, alpha, beta, gamma = pose.tolist()
        R = np.array(rotation_rows(alpha, beta, gamma)).reshape(3, 3)
        rho = R @ self.qT  # (3, 6): CoM -> top joint
        limb = rho - self.pT
        limb[0] += x
        limb[1] += y
        limb[2] += z
        L = np.sqrt(_ONES3 @ (limb * limb))
        if L.min() < 1e-9:
            raise KinematicsError("a limb has zero length: top and base joints coincide")
        u = limb / L
        H = np.empty((6, 6))
        H[:3] = u
        H[3] = rho[1] * u[2] - rho[2] * u[1]
        H[4] = rho[2] * u[0] - rho[0] * u[2]
        H[5] = rho[0] * u[1] - rho[1] * u[0]
        return L, H


def rotvec_from_rows(m: tuple[float, ...]) -> tuple[float, float, float]:
    """Rotation vector of a rotation matrix given row-major (log map, angle in [0, pi])."""
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = m
    trace = m00 + m11 + m22
    # Shepperd: the quaternion from its largest component, chosen as scipy does (first maximum of
    # m00, m11, m22, trace)
    if m00 >= m11 and m00 >= m22 and m00 >= trace:
        qx, qy, qz, qw = 1.0 - trace + 2.0 * m00, m10 + m01, m20 + m02, m21 - m12
    elif m11 >= m22 and m11 >= trace:
        qx, qy, qz, qw = m01 + m10, 1.0 - trace + 2.0 * m11, m21 + m12, m02 - m20
    elif m22 >= trace:
        qx, qy, qz, qw = m02 + m20, m12 + m21, 1.0 - trace + 2.0 * m22, m10 - m01
    else:
        qx, qy, qz, qw = m21 - m12, m02 - m20, m10 - m01, 1.0 + trace
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if qw < 0.0:
        norm = -norm
    qx, qy, qz, qw = qx / norm, qy / norm, qz / norm, qw / norm
    angle = 2.0 * math.atan2(math.sqrt(qx * qx + qy * qy + qz * qz), qw)
    if angle <= 1e-3:
        a2 = angle * angle
        scale = 2.0 + a2 / 12.0 + 7.0 * a2 * a2 / 2880.0
    else:
        scale = angle / math.sin(angle / 2.0)
    return scale * qx, scale * qy, scale * qz


def orientation_error(euler: np.ndarray, euler_d: np.ndarray) -> np.ndarray:
    """Rotation vector of R(euler) R(euler_d)^T (base frame, rad): measured relative to desired."""
    a = rotation_rows(*(float(v) for v in euler))
    d = rotation_rows(*(float(v) for v in euler_d))
    rows = tuple(
        a[3 * i] * d[3 * j] + a[3 * i + 1] * d[3 * j + 1] + a[3 * i + 2] * d[3 * j + 2]
        for i in range(3)
        for j in range(3)
    )
    return np.array(rotvec_from_rows(rows))


def finite6(name: str, values: object, who: str) -> np.ndarray:
    """`values` as a (6,) float array; ModelError naming `name` unless six finite values."""
    arr = np.asarray(values, dtype=float)
    # one float sum is cheaper than np.all(np.isfinite(arr)); an overflowing sum is re-checked
    if arr.shape != (6,) or not (math.isfinite(float(arr.sum())) or np.all(np.isfinite(arr))):
        raise ModelError(f"{who}: {name} needs six finite values, got {values}")
    return arr


def condition_number(H: np.ndarray) -> float:
    """2-norm condition number of H from its singular values (inf when singular)."""
    s = np.linalg.svd(H, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf

