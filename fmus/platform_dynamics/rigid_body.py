"""Compact 6x6 rigid-body dynamics of the Stewart platform (Nanua, eqs. 12-18 and Appendix A).

Everything is in the base frame (no limb frames, so no limb-frame singularity). Per limb i, with
u the unit limb vector, L its length, rho = R_base_top q_i the lever arm CoM -> top joint and
s the top joint:

* limb swing rate ``omega_perp = u x udot``, ``udot = (sdot - Ldot u) / L``, ``Ldot = u . sdot``;
* the force ``F3`` the top member applies to the limb at the top joint is affine in the top joint
  acceleration ``a_s`` (eq. 13 inverted, ``D_i^-1 = K_i``)::

      F3 = K a_s + k,   K = A (I - u u^T) + m_u u u^T,   A = I_s / L^2,
      I_s = m_l b_l^2 + J_l + m_u e^2 + J_u,   e = L - b_u,
      k = [(2 m_u e - 2 I_s / L) Ldot udot - J_ua sigma (u x udot)
           - (m_l b_l + m_u e) (g - (g.u) u)] / L + (m_u b_u |udot|^2 - F - m_u g.u) u

  with ``sigma = omega . u`` the spin of the upper part (equal to the top member's, eq. 16);
* ``a_s = a + alpha x rho + omega x (omega x rho)`` (eqs. 14-15);
* the axial torque the top member applies to the upper part is
  ``tau u``, ``tau = J_ua (u . alpha + omega . udot)`` (eq. 17 with the transport term kept);
* the top member: ``m a = m g - sum F3 + f_ext``,
  ``J alpha + omega x J omega = -sum rho x F3 - sum tau u + m_ext`` (eq. 12, Euler's sign), with
  ``[f_ext; m_ext]`` an external wrench (base frame, moment about the CoM; zero by default: a
  contact or a push, see fmus/environment).

Eliminating F3 and tau gives ``M(pose) [a; alpha] = b(pose, twist, F)`` with the symmetric
positive definite 6x6 matrix (eq. 18 in the base frame)::

    M = [[m I + sum K, -sum K rho^],
         [sum rho^ K,   J_base - sum rho^ K rho^ + J_ua sum u u^T]]

``K = A I + (m_u - A) u u^T`` makes the assembly cheap: ``sum B^T K B = A-part + H diag(m_u - A) H^T``
with ``H`` the limb Jacobian (column ``[u; rho x u]``).

This numpy implementation is the readable reference; its limb kinematics (R, rho, u, L, H) are
`fmus.common.kinematics` (`inverse_kinematics`, `jacobian_from_limbs`). `RigidBodyModel.advance`
(the FMU's hot path) runs the same equations in the numba kernels of `fmus.platform_dynamics.kernels`
when numba is available (``backend="auto"``), and falls back to this code otherwise or on any kernel
failure.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from types import ModuleType

import numpy as np

from fmus.common.errors import ModelError
from fmus.common.kinematics import (
    EULER_SINGULARITY_COS,
    Geometry,
    euler_rates_from_omega,
    inverse_kinematics,
    jacobian_from_limbs,
)
from fmus.common.parameters import REFERENCE, PlatformParameters

#: Below this limb length (m) the limb direction is undefined and the model refuses the pose.
MIN_LIMB_LENGTH = 1e-3
#: Above this condition number H is treated as singular (holding forces, geometry checks).
MAX_H_CONDITION = 1e8


@dataclass(frozen=True)
class RigidBodyParameters:
    """Masses and inertias of the 13 bodies and gravity (SI).

    Top member: ``mass`` and ``J_top`` (3x3, about its CoM, top frame axes). Lower limb part: mass
    ``m_lower``, CoM at ``b_lower`` from the base joint, transverse inertia ``J_lower`` about its
    CoM. Upper part: mass ``m_upper``, CoM at ``b_upper`` from the top joint, transverse inertia
    ``J_upper`` and axial inertia ``J_upper_axial`` about its CoM. ``gravity`` acts along -z.
    """

    mass: float
    J_top: np.ndarray
    m_lower: float
    b_lower: float
    J_lower: float
    m_upper: float
    b_upper: float
    J_upper: float
    J_upper_axial: float
    gravity: float

    def __post_init__(self) -> None:
        scalars = ("mass", "m_lower", "b_lower", "J_lower", "m_upper", "b_upper", "J_upper",
                   "J_upper_axial", "gravity")
        for name in scalars:
            value = getattr(self, name)
            if not isinstance(value, int | float | np.floating) or not math.isfinite(value):
                raise ModelError(f"parameter {name} must be a finite number, got {value!r}")
            object.__setattr__(self, name, float(value))
        if self.mass <= 0.0:
            raise ModelError(f"parameter mass (top member) must be positive, got {self.mass}")
        for name in scalars[1:]:
            if getattr(self, name) < 0.0:
                raise ModelError(f"parameter {name} must not be negative, got {getattr(self, name)}")
        J = np.array(self.J_top, dtype=float)
        if J.shape != (3, 3) or not np.all(np.isfinite(J)):
            raise ModelError("parameter J_top must be a finite 3x3 matrix")
        if not np.allclose(J, J.T, rtol=0.0, atol=1e-12 * max(1.0, np.abs(J).max())):
            raise ModelError("parameter J_top (top member inertia) must be symmetric")
        principal = np.linalg.eigvalsh(J)
        if principal[0] <= 0.0:
            raise ModelError(f"parameter J_top (top member inertia) must be positive definite, "
                             f"principal moments {principal}")
        tol = 1e-12 * principal[-1]
        if principal[0] + principal[1] < principal[2] - tol:
            raise ModelError(f"parameter J_top violates the triangle inequality of a rigid body "
                             f"(principal moments {principal})")
        object.__setattr__(self, "J_top", J)

    @classmethod
    def from_platform(cls, params: PlatformParameters = REFERENCE) -> RigidBodyParameters:
        """The rigid-body part of a PlatformParameters set."""
        top, limb = params.top, params.limb
        return cls(
            mass=top.mass,
            J_top=top.inertia(),
            m_lower=limb.m_lower,
            b_lower=limb.b_lower,
            J_lower=limb.J_lower,
            m_upper=limb.m_upper,
            b_upper=limb.b_upper,
            J_upper=limb.J_upper,
            J_upper_axial=limb.J_upper_axial,
            gravity=params.gravity,
        )


@dataclass
class PlatformState:
    """Integrated state: pose [x, y, z, alpha, beta, gamma] and twist [v; omega] (base frame)."""

    pose: np.ndarray = field(default_factory=lambda: np.array(REFERENCE.nominal_pose, dtype=float))
    twist: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self) -> None:
        self.pose = np.array(self.pose, dtype=float).reshape(6)
        self.twist = np.array(self.twist, dtype=float).reshape(6)

    def to_array(self) -> np.ndarray:
        """Flat [pose; twist] (12,) for ODE solvers."""
        return np.concatenate([self.pose, self.twist])

    @classmethod
    def from_array(cls, y: np.ndarray) -> PlatformState:
        """Inverse of `to_array`."""
        y = np.asarray(y, dtype=float)
        return cls(y[:6].copy(), y[6:12].copy())


def _as_params(params: RigidBodyParameters | PlatformParameters) -> RigidBodyParameters:
    if isinstance(params, RigidBodyParameters):
        return params
    if isinstance(params, PlatformParameters):
        return RigidBodyParameters.from_platform(params)
    raise ModelError(f"params must be RigidBodyParameters or PlatformParameters, got {type(params)}")


_KERNELS: ModuleType | None | bool = None  # the kernels module once loaded, False when unavailable
BACKENDS = ("auto", "numba", "numpy")


def _kernels() -> ModuleType | None:
    """`fmus.platform_dynamics.kernels` if numba can be used (imported on first use: importing
    numba costs ~0.5 s), else None (numba missing, or STEWART_NO_NUMBA=1)."""
    global _KERNELS
    if _KERNELS is None:
        _KERNELS = False
        if os.environ.get("STEWART_NO_NUMBA", "").strip() in ("", "0"):
            from fmus.platform_dynamics import kernels

            if kernels.AVAILABLE:
                _KERNELS = kernels
    return _KERNELS or None


_ONES3 = np.ones(3)
_ONES6 = np.ones(6)
_P1 = np.array([1, 2, 0])
_P2 = np.array([2, 0, 1])


class RigidBodyModel:
    """The compact model for one geometry and parameter set.

    `accelerations(pose, twist, forces)`, `ode_rhs` and `rk4_step` are the numpy reference: one
    vectorised evaluation of the six limbs, the 6x6 assembly and a dense solve. `advance` (n RK4
    steps plus the limb outputs) is the fast path: numba kernels with ``backend`` "auto" (numba if
    importable) or "numba" (ModelError if it is not), numpy with "numpy".
    """

    def __init__(self, geometry: Geometry, params: RigidBodyParameters | PlatformParameters,
                 backend: str = "auto") -> None:
        if backend not in BACKENDS:
            raise ModelError(f"backend must be one of {BACKENDS}, got {backend!r}")
        self.geometry = geometry
        self.params = p = _as_params(params)
        self._g_z = -p.gravity
        self._mass = p.mass
        self._J_top = p.J_top
        self._m_upper, self._b_upper, self._J_upper_axial = p.m_upper, p.b_upper, p.J_upper_axial
        self._Is_const = p.m_lower * p.b_lower**2 + p.J_lower + p.J_upper
        self._mlbl = p.m_lower * p.b_lower
        self._m_u_b_u = p.m_upper * p.b_upper
        kernels = None if backend == "numpy" else _kernels()
        if backend == "numba" and kernels is None:
            raise ModelError("backend 'numba' requested but numba is unavailable (or STEWART_NO_NUMBA=1)")
        #: the packed model vector of the numba kernels, None on the numpy backend
        self.packed: np.ndarray | None = None
        if kernels is not None:
            self.packed = kernels.pack_model(
                geometry.p_base_joint, geometry.q_top_joint, p.J_top, p.mass, p.m_upper, p.b_upper,
                p.J_upper_axial, self._g_z, self._Is_const, self._mlbl, self._m_u_b_u,
                MIN_LIMB_LENGTH, EULER_SINGULARITY_COS,
            )
        self._out = np.empty(24)

    @property
    def backend(self) -> str:
        """"numba" or "numpy": the implementation `advance` uses."""
        return "numpy" if self.packed is None else "numba"

    # ------------------------------------------------------------------ building blocks
    def _limbs(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """R_base_top, rho (3,6), u (3,6), L (6,) (component-major, one column per limb) and H (6,6):
        `kinematics.inverse_kinematics` + `jacobian_from_limbs` with the model's pose checks."""
        if not math.isfinite(float(np.sum(pose))):
            raise ModelError(f"pose is not finite: {pose}")
        beta = float(pose[4])
        if abs(math.cos(beta)) < EULER_SINGULARITY_COS:
            raise ModelError(f"Euler angles singular at beta = {beta:.6g} rad (+-90 deg)")
        kin = inverse_kinematics(self.geometry, pose)
        L = kin.length
        if min(L.tolist()) < MIN_LIMB_LENGTH:
            i = int(np.argmin(L))
            raise ModelError(f"limb {i + 1} length {L[i]:.3g} m is below {MIN_LIMB_LENGTH} m: "
                             "the limb direction is singular")
        return kin.R_base_top, kin.r_top_joint.T, kin.unit.T, L, jacobian_from_limbs(kin)

    def _assemble(
        self, pose: np.ndarray, twist: np.ndarray, forces: np.ndarray, wrench: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """M (6,6), b (6,), L (6,), Ldot (6,) at one state (hot path, see the module docstring).

        Vectors are numpy (3, 6) arrays; the per-limb scalar algebra runs on Python floats, which
        is cheaper than numpy calls on six-element arrays.
        """
        m_u, b_u, J_ua, g_z = self._m_upper, self._b_upper, self._J_upper_axial, self._g_z
        Is_const, mlbl, m_u_b_u = self._Is_const, self._mlbl, self._m_u_b_u
        R, rho, u, L, H = self._limbs(pose)
        w0, w1, w2 = wl = twist[3:].tolist()
        W = np.array([[0.0, -w2, w1], [w2, 0.0, -w0], [-w1, w0, 0.0]])
        w_x_rho = W @ rho
        sdot = w_x_rho + twist[:3, None]
        centripetal = W @ w_x_rho  # omega x (omega x rho)
        u_x_sdot = u[_P1] * sdot[_P2] - u[_P2] * sdot[_P1]  # row-wise cross product
        # per-limb dot products: u.sdot, u.c, |sdot|^2, omega.u
        dots = (_ONES3 @ (np.concatenate((u, u, sdot), axis=1) * np.concatenate((sdot, centripetal, sdot),
                                                                                axis=1))).tolist()
        sig = (twist[3:] @ u).tolist()
        w_dot_v = wl[0] * twist[0] + wl[1] * twist[1] + wl[2] * twist[2]  # omega.sdot = omega.v
        c_sdot, c_u, c_uxs, c_A, c_grav, c_beta, Ldot_l = [], [], [], [], [], [], []
        w_dot_udot_l = []
        forces_l = forces.tolist()
        u_z = u[2].tolist()
        for i, Li in enumerate(L.tolist()):
            invL = 1.0 / Li
            Ldot = dots[i]
            udot2 = (dots[12 + i] - Ldot * Ldot) * invL * invL
            e = Li - b_u
            Is = Is_const + m_u * e * e
            A = Is * invL * invL
            beta = m_u - A
            mgrav = (mlbl + m_u * e) * invL
            gu = g_z * u_z[i]
            c1 = 2.0 * (m_u * e - Is * invL) * Ldot * invL  # coefficient of udot
            # f = K c + k = c1 udot - J_ua sigma/L^2 (u x sdot) + axial u + A c - mgrav g_z e_z
            axial = m_u_b_u * udot2 - forces_l[i] - m_u * gu + mgrav * gu + beta * dots[6 + i]
            c_sdot.append(c1 * invL)
            c_u.append(axial - c1 * invL * Ldot)
            c_uxs.append(-J_ua * sig[i] * invL * invL)
            c_A.append(A)
            c_grav.append(mgrav * g_z)
            c_beta.append(beta)
            Ldot_l.append(Ldot)
            w_dot_udot_l.append((w_dot_v - Ldot * sig[i]) * invL)
        coef = np.array([c_sdot, c_u, c_uxs, c_A, c_beta, c_grav, w_dot_udot_l])
        # f = c_sdot sdot + c_u u + c_uxs (u x sdot) + A c - mgrav g_z e_z, as one contraction
        vectors = np.concatenate((sdot, u, u_x_sdot, centripetal)).reshape(4, 3, 6)
        f = (vectors * coef[:4, None, :]).sum(axis=0)
        f[2] -= coef[5]
        A = coef[3]
        # mass matrix: H diag(beta) H^T + sum A B^T B + blockdiag(m I, J_base) + J_ua sum [0;u][0;u]^T
        M = (H * coef[4]) @ H.T
        rA = rho * A
        rot = R @ self._J_top @ R.T
        Jw0, Jw1, Jw2 = (rot @ twist[3:]).tolist()
        rot -= rA @ rho.T
        if J_ua > 0.0:
            rot += J_ua * (u @ u.T)
        M[3:, 3:] += rot
        trace = float(rA.ravel() @ rho.ravel())
        M[3, 3] += trace
        M[4, 4] += trace
        M[5, 5] += trace
        diag = self._mass + sum(c_A)
        M[0, 0] += diag
        M[1, 1] += diag
        M[2, 2] += diag
        a0, a1, a2 = (rho @ A).tolist()  # upper right block -skew(sum A rho), lower left its transpose
        M[0, 4] += a2
        M[4, 0] += a2
        M[0, 5] -= a1
        M[5, 0] -= a1
        M[1, 3] -= a2
        M[3, 1] -= a2
        M[1, 5] += a0
        M[5, 1] += a0
        M[2, 3] += a1
        M[3, 2] += a1
        M[2, 4] -= a0
        M[4, 2] -= a0
        # right-hand side: [m g - sum f; -omega x J omega - sum rho x f - J_ua sum (omega.udot) u]
        F_rf = (rho @ f.T).tolist()  # sum_i rho_i f_i^T
        fs0, fs1, fs2 = (f @ _ONES6).tolist()
        t0, t1, t2 = (u @ coef[6]).tolist()
        b = np.array(
            [
                -fs0,
                -fs1,
                -fs2 + self._mass * g_z,
                -(w1 * Jw2 - w2 * Jw1) - (F_rf[1][2] - F_rf[2][1]) - J_ua * t0,
                -(w2 * Jw0 - w0 * Jw2) - (F_rf[2][0] - F_rf[0][2]) - J_ua * t1,
                -(w0 * Jw1 - w1 * Jw0) - (F_rf[0][1] - F_rf[1][0]) - J_ua * t2,
            ]
        )
        if wrench is not None:
            b += wrench  # the external wrench [f_ext; m_ext] acts on the top member alone
        return M, b, L, np.array(Ldot_l)

    # ------------------------------------------------------------------ public API
    def mass_matrix(self, pose: np.ndarray) -> np.ndarray:
        """The 6x6 matrix of eq. (18) in the base frame (acts on [a; alpha])."""
        pose = np.asarray(pose, dtype=float)
        return self._assemble(pose, np.zeros(6), np.zeros(6))[0]

    def accelerations(self, pose: np.ndarray, twist: np.ndarray, forces: np.ndarray,
                      wrench: np.ndarray | None = None) -> np.ndarray:
        """[a; alpha] (6,): CoM acceleration and angular acceleration, base frame, under the
        actuator forces and an optional external wrench [f_ext; m_ext] (6,) (base frame, at the CoM).

        Raises ModelError at a singular pose or when the result is not finite.
        """
        M, b, _, _ = self._assemble(pose, twist, forces, _wrench(wrench))
        acc = _solve_spd(M, b)
        return acc

    def derivative(self, state: PlatformState, forces: np.ndarray,
                   wrench: np.ndarray | None = None) -> PlatformState:
        """d/dt of the state: pose rates (Euler rates from omega) and twist rates."""
        acc = self.accelerations(state.pose, state.twist, forces, wrench)
        pose_dot = np.empty(6)
        pose_dot[:3] = state.twist[:3]
        pose_dot[3:] = euler_rates_from_omega(state.pose[3:], state.twist[3:])
        return PlatformState(pose_dot, acc)

    def ode_rhs(self, y: np.ndarray, forces: np.ndarray, wrench: np.ndarray | None = None) -> np.ndarray:
        """Flat form for ODE solvers: y = [pose; twist] (12,) -> dy/dt (12,)."""
        pose = y[:6]
        twist = y[6:12]
        acc = self.accelerations(pose, twist, forces, wrench)
        out = np.empty(12)
        out[:3] = twist[:3]
        out[3:6] = euler_rates_from_omega(pose[3:], twist[3:])
        out[6:] = acc
        return out

    def rk4_step(self, y: np.ndarray, forces: np.ndarray, dt: float,
                 wrench: np.ndarray | None = None) -> np.ndarray:
        """One classical RK4 step of the flat state with constant actuator forces (and wrench)."""
        k1 = self.ode_rhs(y, forces, wrench)
        k2 = self.ode_rhs(y + (0.5 * dt) * k1, forces, wrench)
        k3 = self.ode_rhs(y + (0.5 * dt) * k2, forces, wrench)
        k4 = self.ode_rhs(y + dt * k3, forces, wrench)
        return y + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)

    def advance(self, y: np.ndarray, forces: np.ndarray, dt: float, n: int = 1,
                wrench: np.ndarray | None = None) -> np.ndarray:
        """`n` RK4 steps of `dt` from y (12,) with constant forces (and external wrench, default
        zero): [y_end (12); L (6); Ldot (6)] (24,), a new array.

        The numba kernel when available, else (or when the kernel reports any failure) the numpy
        reference `rk4_step` / `limb_lengths_and_rates`, which raises the usual ModelError (the
        state non-finite, a singular pose, ...). The result of the numba path equals the numpy one
        to rounding (tests/unit/test_kernels_platform.py)."""
        y = np.ascontiguousarray(y, dtype=float)
        forces = np.ascontiguousarray(forces, dtype=float)
        w = _wrench(wrench)
        if self.packed is not None:
            w_kernel = _ZERO_WRENCH if w is None else np.ascontiguousarray(w)
            status = _kernels().advance(y, forces, w_kernel, float(dt), int(n), self.packed, self._out)
            if status == 0:
                return self._out.copy()
        for _ in range(n):
            y = self.rk4_step(y, forces, dt, w)
        if not np.all(np.isfinite(y)):
            raise ModelError("the state became non-finite")
        L, Ldot = self.limb_lengths_and_rates(y[:6], y[6:])
        return np.concatenate([y, L, Ldot])

    def limb_lengths_and_rates(self, pose: np.ndarray, twist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """L (6,) and Ldot = H^T twist (6,)."""
        _, rho, u, L, _ = self._limbs(np.asarray(pose, dtype=float))
        w0, w1, w2 = twist[3:].tolist()
        W = np.array([[0.0, -w2, w1], [w2, 0.0, -w0], [-w1, w0, 0.0]])
        sdot = W @ rho + twist[:3, None]
        return L, _ONES3 @ (u * sdot)

    def check_pose(self, pose: np.ndarray, max_condition: float = MAX_H_CONDITION,
                   what: str = "pose") -> np.ndarray:
        """Raise ModelError unless `pose` is regular (limb lengths, Euler angles, H condition,
        positive definite mass matrix); return H there."""
        pose = np.asarray(pose, dtype=float)
        if pose.shape != (6,):
            raise ModelError(f"{what} must have 6 entries, got shape {pose.shape}")
        try:
            H = self._limbs(pose)[4]
        except ModelError as err:
            raise ModelError(f"{what}: {err}") from err
        cond = np.linalg.cond(H)
        if not np.isfinite(cond) or cond > max_condition:
            raise ModelError(f"{what} {pose.tolist()} is singular: H has condition number {cond:.3g} "
                             f"(impossible geometry or a singular configuration)")
        try:
            np.linalg.cholesky(self.mass_matrix(pose))
        except np.linalg.LinAlgError as err:
            raise ModelError(f"{what}: the mass matrix is not positive definite") from err
        return H

    def holding_forces(self, pose: np.ndarray) -> np.ndarray:
        """Actuator forces F (6,) that hold the platform at rest at `pose` (limb weight included)."""
        pose = np.asarray(pose, dtype=float)
        H = self.check_pose(pose, what="holding forces: pose")
        # at rest b(F) = b(0) + H F (the forces enter only through k = ... - F u); b = 0 holds it
        _, b0, _, _ = self._assemble(pose, np.zeros(6), np.zeros(6))
        return np.linalg.solve(H, -b0)


_ZERO_WRENCH = np.zeros(6)


def _wrench(wrench: np.ndarray | None) -> np.ndarray | None:
    """The external wrench as a float (6,) array, None when absent."""
    if wrench is None:
        return None
    w = np.asarray(wrench, dtype=float)
    if w.shape != (6,):
        raise ModelError(f"the external wrench must have 6 entries [f_ext; m_ext], got shape {w.shape}")
    return w


def _solve_spd(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    try:
        acc = np.linalg.solve(M, b)
    except np.linalg.LinAlgError as err:
        raise ModelError(f"the 6x6 mass matrix is singular: {err}") from err
    if not np.all(np.isfinite(acc)):
        raise ModelError("the accelerations are not finite (singular mass matrix or non-finite input)")
    return acc


def accelerations(
    geometry: Geometry,
    params: RigidBodyParameters | PlatformParameters,
    pose: np.ndarray,
    twist: np.ndarray,
    forces: np.ndarray,
) -> np.ndarray:
    """[a; alpha] of the top member (base frame) for actuator forces F (N, positive extends)."""
    return RigidBodyModel(geometry, params).accelerations(
        np.asarray(pose, dtype=float), np.asarray(twist, dtype=float), np.asarray(forces, dtype=float)
    )


def mass_matrix(geometry: Geometry, params: RigidBodyParameters | PlatformParameters,
                pose: np.ndarray) -> np.ndarray:
    """The symmetric positive definite 6x6 matrix of eq. (18), base frame, acting on [a; alpha]."""
    return RigidBodyModel(geometry, params).mass_matrix(pose)


def holding_forces(
    geometry: Geometry, params: RigidBodyParameters | PlatformParameters, pose: np.ndarray
) -> np.ndarray:
    """The actuator forces F (6,) (N) that hold the platform still at `pose`, limbs' weight included."""
    return RigidBodyModel(geometry, params).holding_forces(pose)
