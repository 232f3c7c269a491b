"""Kinematics of the 6-6 Stewart platform (pure numpy, no FMI).

Conventions (docs/CONVENTIONS.md): pose = [x, y, z, alpha, beta, gamma] with the position of the top
member's centre of mass in the base frame and Z-Y-X Euler angles, R_base_top = Rz(gamma) Ry(beta)
Rx(alpha) (Appendix A). Twist = [v; omega], both in the base frame. H column i = [u_i; r_i x u_i] with
u_i the unit limb vector and r_i = R_base_top q_i, so that Ldot = H^T twist and wrench = H F
(moments about the centre of mass, base frame).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from types import ModuleType

import numpy as np

from fmus.common.errors import KinematicsError, ModelError
from fmus.common.parameters import REFERENCE, JointLayout

__all__ = [
    "EULER_SINGULARITY_COS", "Geometry", "KinematicsError", "LimbKinematics", "euler_rates_from_omega",
    "forward_kinematics", "inverse_kinematics", "jacobian_H", "jacobian_from_limbs", "limb_rates",
    "omega_from_euler_rates", "rotation_matrix",
]

def _limbs() -> ModuleType:
    """`fmus.common.limb_kernel`, the limb equations (imported on first use: it imports numba, which
    a host that only reads the geometry's names need not pay for)."""
    from fmus.common import limb_kernel

    return limb_kernel


#: Below this |cos(beta)| the Euler-angle rates are singular (beta = +-90 deg).
EULER_SINGULARITY_COS = 1e-6


def rotation_matrix(alpha: float, beta: float, gamma: float) -> np.ndarray:
    """R_base_top = Rz(gamma) @ Ry(beta) @ Rx(alpha), Appendix A's matrix (`limb_kernel.rotation`)."""
    R = np.empty((3, 3))
    _limbs().rotation(float(alpha), float(beta), float(gamma), R)
    return R


def _euler_rate_matrix(euler: np.ndarray) -> np.ndarray:
    """E with omega_base = E @ [alpha_dot, beta_dot, gamma_dot] for Z-Y-X angles."""
    _, beta, gamma = euler
    cb, sb = np.cos(beta), np.sin(beta)
    cg, sg = np.cos(gamma), np.sin(gamma)
    # omega = gamma_dot ez + beta_dot Rz ey + alpha_dot Rz Ry ex
    return np.array([[cg * cb, -sg, 0.0], [sg * cb, cg, 0.0], [-sb, 0.0, 1.0]])


def omega_from_euler_rates(euler: np.ndarray, euler_rates: np.ndarray) -> np.ndarray:
    """Angular velocity in the base frame from Z-Y-X Euler-angle rates."""
    return _euler_rate_matrix(np.asarray(euler, dtype=float)) @ np.asarray(euler_rates, dtype=float)


def euler_rates_from_omega(euler: np.ndarray, omega_base: np.ndarray) -> np.ndarray:
    """[alpha_dot, beta_dot, gamma_dot] from the base-frame angular velocity (eq. 19, base-frame form).

    Raises KinematicsError at the Euler singularity beta = +-90 deg.
    """
    _, beta, gamma = euler
    cb = np.cos(beta)
    if abs(cb) < EULER_SINGULARITY_COS:
        raise KinematicsError(f"Euler-angle rates are singular at beta = {beta:.6g} rad (+-90 deg)")
    sb = np.sin(beta)
    cg, sg = np.cos(gamma), np.sin(gamma)
    wx, wy, wz = omega_base
    alpha_dot = (cg * wx + sg * wy) / cb
    beta_dot = -sg * wx + cg * wy
    gamma_dot = wz + sb * alpha_dot
    return np.array([alpha_dot, beta_dot, gamma_dot])


@dataclass(frozen=True)
class Geometry:
    """Joint positions: p_base_joint (6, 3) in the base frame, q_top_joint (6, 3) in the top frame (m)."""

    p_base_joint: np.ndarray
    q_top_joint: np.ndarray

    def __post_init__(self) -> None:
        for name in ("p_base_joint", "q_top_joint"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (6, 3):
                raise ModelError(f"geometry: {name} must have shape (6, 3), got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ModelError(f"geometry: {name} has non-finite entries")
            object.__setattr__(self, name, arr)
        for name, arr in (("p_base_joint", self.p_base_joint), ("q_top_joint", self.q_top_joint)):
            gaps = np.linalg.norm(arr[:, None, :] - arr[None, :, :], axis=2) + np.eye(6)
            if gaps.min() < 1e-6:
                raise ModelError(f"geometry: two joints of {name} coincide")
        if np.linalg.matrix_rank(self.p_base_joint - self.p_base_joint.mean(axis=0), tol=1e-9) < 2:
            raise ModelError("geometry: the base joints are collinear")
        if np.linalg.matrix_rank(self.q_top_joint - self.q_top_joint.mean(axis=0), tol=1e-9) < 2:
            raise ModelError("geometry: the top joints are collinear")

    @cached_property
    def limb_layout(self) -> tuple[np.ndarray, np.ndarray]:
        """p_base_joint.T and q_top_joint.T flattened (18,) each, component-major: the joint layout of
        the compiled limb kernel (`fmus.common.limb_kernel`), computed once per geometry."""
        return (np.ascontiguousarray(self.p_base_joint.T).ravel(),
                np.ascontiguousarray(self.q_top_joint.T).ravel())

    @classmethod
    def from_layout(cls, layout: JointLayout) -> Geometry:
        """Joints generated from the radii and angles of a JointLayout."""
        if layout.base_radius <= 0 or layout.top_radius <= 0:
            raise ModelError("geometry: joint circle radii must be positive")
        return cls(layout.base_joints(), layout.top_joints())

    @classmethod
    def reference(cls) -> Geometry:
        """The reference geometry of fmus.common.parameters.REFERENCE."""
        return cls.from_layout(REFERENCE.joints)


@dataclass(frozen=True)
class LimbKinematics:
    """Inverse kinematics at one pose; all vectors in the base frame, one row per limb."""

    R_base_top: np.ndarray  # (3, 3)
    r_top_joint: np.ndarray  # (6, 3): R_base_top q_i, CoM -> top joint
    s_top_joint: np.ndarray  # (6, 3): top joint positions
    limb: np.ndarray  # (6, 3): base joint -> top joint
    length: np.ndarray  # (6,)
    unit: np.ndarray  # (6, 3)


def inverse_kinematics(geometry: Geometry, pose: np.ndarray) -> LimbKinematics:
    """Limb vectors, lengths and unit vectors at a pose (Appendix A: s_i = R q_i + r, l_i = s_i - p_i),
    by `limb_kernel.limbs`. KinematicsError for a non-finite pose or a zero-length limb."""
    limb_kernel = _limbs()
    pose = np.ascontiguousarray(pose, dtype=float)
    p, q = geometry.limb_layout
    R, rho, u, L = np.empty((3, 3)), np.empty((3, 6)), np.empty((3, 6)), np.empty(6)
    status = limb_kernel.limb_vectors(pose, p, q, limb_kernel.ZERO_LENGTH, 0.0, R, rho, u, L)
    if status == limb_kernel.LIMB_TOO_SHORT:
        R = rotation_matrix(*pose[3:])
        gaps = np.linalg.norm(geometry.q_top_joint @ R.T + pose[:3] - geometry.p_base_joint, axis=1)
        i = int(np.argmin(gaps))
        raise KinematicsError(f"limb {i + 1} has zero length: top and base joints coincide")
    if status != limb_kernel.OK:
        limb_kernel.raise_status(status, pose)
    r = rho.T
    return LimbKinematics(R, r, r + pose[:3], (r - geometry.p_base_joint) + pose[:3], L, u.T)


def jacobian_from_limbs(kin: LimbKinematics) -> np.ndarray:
    """H (6x6) from inverse-kinematics results: column i = [u_i; r_i x u_i] (`limb_kernel.jacobian`)."""
    H = np.empty((6, 6))
    _limbs().jacobian(kin.r_top_joint.T, kin.unit.T, H)
    return H


def jacobian_H(geometry: Geometry, pose: np.ndarray) -> np.ndarray:
    """H at a pose: Ldot = H^T [v; omega], wrench [f; m] = H F (eqs. 1-2)."""
    return _limbs().LimbKernel(geometry).jacobian(pose)


def limb_rates(geometry: Geometry, pose: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """Ldot = H^T twist (`limb_kernel.rates`)."""
    kin = inverse_kinematics(geometry, pose)
    Ldot = np.empty(6)
    _limbs().rates(np.asarray(twist, dtype=float), kin.r_top_joint.T, kin.unit.T, Ldot)
    return Ldot


def forward_kinematics(
    geometry: Geometry,
    lengths: np.ndarray,
    seed_pose: np.ndarray,
    tol: float = 1e-12,
    max_iter: int = 50,
    max_condition: float = 1e8,
) -> np.ndarray:
    """Pose from six limb lengths by Newton iteration from a seed pose.

    The Newton step uses dL/dpose = H^T E6 with E6 = blockdiag(I, E(euler)) mapping pose rates to
    the twist. Raises KinematicsError when H is singular (condition number above `max_condition`) or the
    iteration does not converge to |L(pose) - lengths| < tol within max_iter steps.
    """
    lengths = np.asarray(lengths, dtype=float)
    if lengths.shape != (6,) or not np.all(np.isfinite(lengths)):
        raise KinematicsError(f"forward kinematics: need six finite limb lengths, got {lengths}")
    pose = np.array(seed_pose, dtype=float)
    residual = np.inf
    for _ in range(max_iter):
        kin = inverse_kinematics(geometry, pose)
        residual_vec = kin.length - lengths
        residual = float(np.max(np.abs(residual_vec)))
        if residual < tol:
            return pose
        H = jacobian_from_limbs(kin)
        E6 = np.eye(6)
        E6[3:, 3:] = _euler_rate_matrix(pose[3:])
        J = H.T @ E6
        cond = np.linalg.cond(J)
        if not np.isfinite(cond) or cond > max_condition:
            raise KinematicsError(
                f"forward kinematics: singular pose (condition number {cond:.3g}) near {pose.tolist()}"
            )
        pose = pose - np.linalg.solve(J, residual_vec)
    raise KinematicsError(
        f"forward kinematics did not converge in {max_iter} iterations (residual {residual:.3g} m)"
    )
