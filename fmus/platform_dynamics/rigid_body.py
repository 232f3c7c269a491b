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

The equations are written once, in `fmus.platform_dynamics.kernels` (scalar loops over the six
limbs on the limb kinematics of `fmus.common.limb_kernel`, the 6x6 solve of `fmus.common.linear6`),
compiled with numba where it is present and plain Python otherwise; `RigidBodyModel` is their
numpy-facing interface. Their independent check is the 13-body Newton-Euler formulation of
`fmus.platform_dynamics.reference.newton_euler` (tests/unit/test_newton_euler.py), with energy and
power balances and the analytic holding forces (tests/unit/test_rigid_body.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fmus.common.errors import ModelError
from fmus.common.kinematics import EULER_SINGULARITY_COS, Geometry, inverse_kinematics, jacobian_H
from fmus.common.linear6 import solve6_entry
from fmus.common.parameters import REFERENCE, PlatformParameters
from fmus.platform_dynamics import kernels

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


BACKENDS = ("auto", "numba", "python", "numpy")


class RigidBodyModel:
    """The compact model for one geometry and parameter set.

    The equations are the kernels of `fmus.platform_dynamics.kernels` (written once): compiled with
    ``backend`` "auto" (numba where importable) or "numba" (ModelError if it is not), the same source
    as plain Python with "python" ("numpy", its former name, is accepted).
    """

    def __init__(self, geometry: Geometry, params: RigidBodyParameters | PlatformParameters,
                 backend: str = "auto") -> None:
        if backend not in BACKENDS:
            raise ModelError(f"backend must be one of {BACKENDS}, got {backend!r}")
        if backend == "numba" and not kernels.AVAILABLE:
            raise ModelError("backend 'numba' requested but numba is unavailable (or STEWART_NO_NUMBA=1)")
        self.geometry = geometry
        self.params = p = _as_params(params)
        self._g_z = -p.gravity
        self._mass = p.mass
        compiled = kernels.AVAILABLE and backend in ("auto", "numba")
        self._entries = kernels.COMPILED if compiled else kernels.PLAIN
        #: the packed model vector of the kernels
        self.packed = kernels.pack_model(
            geometry.p_base_joint, geometry.q_top_joint, p.J_top, p.mass, p.m_upper, p.b_upper,
            p.J_upper_axial, self._g_z, p.m_lower * p.b_lower**2 + p.J_lower + p.J_upper,
            p.m_lower * p.b_lower, p.m_upper * p.b_upper, MIN_LIMB_LENGTH, EULER_SINGULARITY_COS,
        )
        self._out = np.empty(24)

    @property
    def backend(self) -> str:
        """"numba" or "python": how the kernels run."""
        return "numba" if self._entries is kernels.COMPILED else "python"

    # ------------------------------------------------------------------ errors
    def _raise(self, status: int, y: np.ndarray) -> None:
        """The ModelError of a kernel status at the state y = [pose; twist] (or a pose)."""
        pose = y[:6]
        if status == kernels.POSE_NOT_FINITE:
            raise ModelError(f"pose is not finite: {pose}")
        if status == kernels.EULER_SINGULAR:
            raise ModelError(f"Euler angles singular at beta = {float(pose[4]):.6g} rad (+-90 deg)")
        if status == kernels.LIMB_TOO_SHORT:
            L = inverse_kinematics(self.geometry, pose).length
            i = int(np.argmin(L))
            raise ModelError(f"limb {i + 1} length {L[i]:.3g} m is below {MIN_LIMB_LENGTH} m: "
                             "the limb direction is singular")
        if status == kernels.SINGULAR_MASS_MATRIX:
            raise ModelError("the 6x6 mass matrix is singular")
        if status == kernels.ACCELERATIONS_NOT_FINITE:
            raise ModelError("the accelerations are not finite (singular mass matrix or non-finite input)")
        raise ModelError("the state became non-finite")

    def _state(self, pose: np.ndarray, twist: np.ndarray) -> np.ndarray:
        y = np.empty(12)
        y[:6] = pose
        y[6:] = twist
        return y

    def _assemble(self, pose: np.ndarray, twist: np.ndarray, forces: np.ndarray,
                  wrench: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """M (6,6) and b (6,) of M [a; alpha] = b (`kernels.assemble`)."""
        y = self._state(pose, twist)
        M, b = np.empty((6, 6)), np.empty(6)
        w = _ZERO_WRENCH if wrench is None else wrench
        status = self._entries.assemble(y, np.ascontiguousarray(forces, dtype=float), w, self.packed, M, b)
        if status != kernels.OK:
            self._raise(status, y)
        return M, b

    # ------------------------------------------------------------------ public API
    def mass_matrix(self, pose: np.ndarray) -> np.ndarray:
        """The 6x6 matrix of eq. (18) in the base frame (acts on [a; alpha])."""
        return self._assemble(np.asarray(pose, dtype=float), np.zeros(6), np.zeros(6))[0]

    def accelerations(self, pose: np.ndarray, twist: np.ndarray, forces: np.ndarray,
                      wrench: np.ndarray | None = None) -> np.ndarray:
        """[a; alpha] (6,): CoM acceleration and angular acceleration, base frame, under the
        actuator forces and an optional external wrench [f_ext; m_ext] (6,) (base frame, at the CoM).

        Raises ModelError at a singular pose or when the result is not finite.
        """
        return self.ode_rhs(self._state(pose, twist), forces, wrench)[6:]

    def derivative(self, state: PlatformState, forces: np.ndarray,
                   wrench: np.ndarray | None = None) -> PlatformState:
        """d/dt of the state: pose rates (Euler rates from omega) and twist rates."""
        return PlatformState.from_array(self.ode_rhs(state.to_array(), forces, wrench))

    def ode_rhs(self, y: np.ndarray, forces: np.ndarray, wrench: np.ndarray | None = None) -> np.ndarray:
        """Flat form for ODE solvers: y = [pose; twist] (12,) -> dy/dt (12,) (`kernels.rhs`)."""
        y = np.ascontiguousarray(y, dtype=float)
        w = _wrench(wrench)
        out = np.empty(12)
        status = self._entries.rhs(y, np.ascontiguousarray(forces, dtype=float),
                                   _ZERO_WRENCH if w is None else w, self.packed, out)
        if status != kernels.OK:
            self._raise(status, y)
        return out

    def rk4_step(self, y: np.ndarray, forces: np.ndarray, dt: float,
                 wrench: np.ndarray | None = None) -> np.ndarray:
        """One classical RK4 step of the flat state with constant actuator forces (and wrench)."""
        return self.advance(y, forces, dt, 1, wrench)[:12]

    def advance(self, y: np.ndarray, forces: np.ndarray, dt: float, n: int = 1,
                wrench: np.ndarray | None = None) -> np.ndarray:
        """`n` RK4 steps of `dt` from y (12,) with constant forces (and external wrench, default
        zero): [y_end (12); L (6); Ldot (6)] (24,), a new array (`kernels.advance`). ModelError when
        a stage fails (the state non-finite, a singular pose, ...)."""
        y = np.ascontiguousarray(y, dtype=float)
        forces = np.ascontiguousarray(forces, dtype=float)
        w = _wrench(wrench)
        w_kernel = _ZERO_WRENCH if w is None else np.ascontiguousarray(w)
        status = self._entries.advance(y, forces, w_kernel, float(dt), int(n), self.packed, self._out)
        if status != kernels.OK:
            self._raise(status, y)
        return self._out.copy()

    def limb_lengths_and_rates(self, pose: np.ndarray, twist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """L (6,) and Ldot = H^T twist (6,)."""
        y = self._state(pose, twist)
        out = np.empty(12)
        status = self._entries.limb_lengths_and_rates(y, self.packed, out)
        if status != kernels.OK:
            self._raise(status, y)
        return out[:6], out[6:]

    def check_pose(self, pose: np.ndarray, max_condition: float = MAX_H_CONDITION,
                   what: str = "pose") -> np.ndarray:
        """Raise ModelError unless `pose` is regular (limb lengths, Euler angles, H condition,
        positive definite mass matrix); return H there."""
        pose = np.asarray(pose, dtype=float)
        if pose.shape != (6,):
            raise ModelError(f"{what} must have 6 entries, got shape {pose.shape}")
        try:
            M = self.mass_matrix(pose)  # checks the pose: finite, Euler angles, limb lengths
        except ModelError as err:
            raise ModelError(f"{what}: {err}") from err
        H = jacobian_H(self.geometry, pose)
        cond = np.linalg.cond(H)
        if not np.isfinite(cond) or cond > max_condition:
            raise ModelError(f"{what} {pose.tolist()} is singular: H has condition number {cond:.3g} "
                             f"(impossible geometry or a singular configuration)")
        try:
            np.linalg.cholesky(M)
        except np.linalg.LinAlgError as err:
            raise ModelError(f"{what}: the mass matrix is not positive definite") from err
        return H

    def holding_forces(self, pose: np.ndarray) -> np.ndarray:
        """Actuator forces F (6,) that hold the platform at rest at `pose` (limb weight included)."""
        pose = np.asarray(pose, dtype=float)
        H = self.check_pose(pose, what="holding forces: pose")
        # at rest b(F) = b(0) + H F (the forces enter only through k = ... - F u); b = 0 holds it
        _, b0 = self._assemble(pose, np.zeros(6), np.zeros(6))
        F = np.empty(6)
        if not solve6_entry(np.ascontiguousarray(H), -b0, F):
            raise ModelError("holding forces: H is singular")
        return F


_ZERO_WRENCH = np.zeros(6)


def _wrench(wrench: np.ndarray | None) -> np.ndarray | None:
    """The external wrench as a float (6,) array, None when absent."""
    if wrench is None:
        return None
    w = np.asarray(wrench, dtype=float)
    if w.shape != (6,):
        raise ModelError(f"the external wrench must have 6 entries [f_ext; m_ext], got shape {w.shape}")
    return w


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
