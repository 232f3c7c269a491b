"""Linearised closed-loop analysis of both control schemes and the starting-gain proposal (pure).

Rigid-body-only models (actuators ignored, as in the paper):

* rate scheme, eq. (5):  M6 qdd + H Kv H^T qd + H Kp H^T q = 0 (per-limb force gains, N/m, N.s/m);
* force scheme, eq. (8): M6 qdd + Kv qd + Kp q = 0 (task-space gains): no H in it.

q = [dp; dtheta] is the small pose error (position, rotation vector, base frame), qd the twist.
M6 is the 6x6 mass matrix in the base frame at the pose. `limb_inclusive_mass_matrix` computes it from
the kinetic energy of the top member and of the limbs under the limb model of Appendix A (a rigid lower
part pivoting about the base joint, an upper part sliding along the limb axis and spinning with the
top member about it); its limb term per top joint is tR_l D_i^-1 lR_t of eq. (18) (D_i^-1 = diag(
I_swing/l^2, I_swing/l^2, m_upper) in limb axes). Any other mass matrix (e.g. the rigid-body module's)
can be passed instead.

Full linear models add, per limb, the cylinder of Appendix B linearised about the valve centre and
mid-pressure (p1 = p2 = (p_s + p_r)/2, so each land sees dp = (p_s - p_r)/2):

    V2/beta dp2/dt =  K_q xs - A2 Ldot + K1 (p1 - p2),   V1/beta dp1/dt = -K_q xs + A1 Ldot - K1 (p1 - p2)
    F = A2 p2 - A1 p1 - c Ldot,   K_q = K_s sqrt(dp)

with chamber volumes (dead volumes included) at the operating limb length, and the valve:
servovalve xs'' + 2 zeta w xs' + w^2 xs = w^2 (x_max / i_rated) i (rate scheme), proportional valve
tau xs' + xs = xs_cmd (force scheme). The controllers are the linear laws without saturation; the
measured force is F (eq. b10, damping included: a load cell in the rod, the HydraulicActuator's
default force_sensor). The load-dependent geometric stiffness (dH/dq F0) and
gravity's moment arm change are neglected (F0 ~ 0.5 kN against a hydraulic stiffness ~ 1e7 N/m).

At the valve centre the flow does not depend on the chamber pressures, so per limb the quantity
sigma = V2 dp2 + V1 dp1 + beta (A2 - A1) dL is conserved exactly (six zero eigenvalues: the pressure
level of each cylinder is set by its history, not by feedback). The closed-loop poles are those of the
dynamics restricted to the invariant subspace sigma = 0; `full_state_matrix` gives the unrestricted
matrix, which has those six zero eigenvalues in addition.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import eigvals, null_space

from fmus.common.errors import ModelError
from fmus.common.geometry_table import geometry_from_values
from fmus.common.kinematics import Geometry, inverse_kinematics, jacobian_from_limbs
from fmus.common.parameters import REFERENCE, PlatformParameters
from fmus.common.schemes import Scheme
from fmus.common.vocabulary import ACTUATORS, PLATFORM
from fmus.controllers.force_controller.force_control import ForceGains
from fmus.controllers.rate_controller.rate_control import RateGains
from fmus.hydraulics.actuator import ActuatorParams


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


# --------------------------------------------------------------------------- rigid body
def top_member_mass_matrix(params: PlatformParameters, R_base_top: np.ndarray) -> np.ndarray:
    """blockdiag(m I, R J_top R^T): the top member alone (base frame, about its CoM)."""
    M6 = np.zeros((6, 6))
    M6[:3, :3] = params.top.mass * np.eye(3)
    M6[3:, 3:] = R_base_top @ params.top.inertia() @ R_base_top.T
    return M6


def limb_inclusive_mass_matrix(
    geometry: Geometry, params: PlatformParameters = REFERENCE, pose: np.ndarray | None = None
) -> np.ndarray:
    """6x6 mass matrix of top member + limbs for the base-frame twist [v; omega] at a pose.

    Kinetic energy T = 1/2 t^T M6 t with, per limb (unit vector u, length l, top-joint velocity
    v_j = v + omega x r): 1/2 m_upper (u.v_j)^2 (axial motion of the upper part) + 1/2 I_swing/l^2
    |u x v_j|^2 (swing about the base joint, I_swing = J_lower + m_lower b_lower^2 + J_upper +
    m_upper (l - b_upper)^2) + 1/2 J_upper_axial (u.omega)^2 (the rod spins with the top member).
    """
    pose = np.asarray(params.nominal_pose if pose is None else pose, dtype=float)
    kin = inverse_kinematics(geometry, pose)
    M6 = top_member_mass_matrix(params, kin.R_base_top)
    limb = params.limb
    for u, l, r in zip(kin.unit, kin.length, kin.r_top_joint, strict=True):
        swing = (
            limb.J_lower
            + limb.m_lower * limb.b_lower**2
            + limb.J_upper
            + limb.m_upper * (l - limb.b_upper) ** 2
        )
        uu = np.outer(u, u)
        K = limb.m_upper * uu + swing / l**2 * (np.eye(3) - uu)
        G = np.hstack([np.eye(3), -_skew(r)])  # v_joint = G [v; omega]
        M6 += G.T @ K @ G
        M6[3:, 3:] += limb.J_upper_axial * uu
    return M6


def _second_order_poles(M6: np.ndarray, C: np.ndarray, K: np.ndarray) -> np.ndarray:
    n = M6.shape[0]
    Minv = np.linalg.inv(M6)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    return _sorted(eigvals(A))


def rigid_body_poles_rate(M6: np.ndarray, H: np.ndarray, kp_limb: float, kv_limb: float) -> np.ndarray:
    """Poles of eq. (5), M6 qdd + H kv H^T qd + H kp H^T q = 0 (kp_limb N/m, kv_limb N.s/m per limb)."""
    return _second_order_poles(M6, kv_limb * H @ H.T, kp_limb * H @ H.T)


def rigid_body_poles_force(M6: np.ndarray, Kp: np.ndarray, Kv: np.ndarray) -> np.ndarray:
    """Poles of eq. (8), M6 qdd + Kv qd + Kp q = 0 with diagonal Kp, Kv (six task directions)."""
    return _second_order_poles(M6, np.diag(np.asarray(Kv, dtype=float)), np.diag(np.asarray(Kp, dtype=float)))


# --------------------------------------------------------------------------- actuators
@dataclass(frozen=True)
class ActuatorLinearisation:
    """Linearised cylinder + valve constants of one limb at its operating length (SI)."""

    K_q: float  # m^2/s: flow per metre of spool opening and per land, K_s sqrt(dp)
    A1: float  # m^2: rod-side area
    A2: float  # m^2: cap-side area
    V1: float  # m^3: rod-side volume at the operating length, dead volume included
    V2: float  # m^3: cap-side volume at the operating length, dead volume included
    beta: float  # Pa: bulk modulus
    K1: float  # m^3/(s Pa): cross-piston leakage
    c: float  # N.s/m: viscous damping
    servo_gain: float  # m/A: spool opening per ampere (max opening / rated current)
    servo_omega: float  # rad/s
    servo_zeta: float  # 1
    prop_tau: float  # s

    @property
    def stiffness(self) -> float:
        """Hydraulic stiffness beta (A2^2/V2 + A1^2/V1) of the blocked cylinder (N/m)."""
        return self.beta * (self.A2**2 / self.V2 + self.A1**2 / self.V1)

    @property
    def force_rate_gain(self) -> float:
        """dF/dt per metre of spool opening with the limb blocked, beta K_q (A2/V2 + A1/V1) (N/(s m))."""
        return self.beta * self.K_q * (self.A2 / self.V2 + self.A1 / self.V1)


def linear_actuator(params: PlatformParameters, length: float) -> ActuatorLinearisation:
    """The linearisation of one limb's actuator at limb length `length` (m)."""
    cyl = params.cylinder
    if not cyl.b2 < length < cyl.b1 + cyl.b2:
        raise ModelError(
            f"linear analysis: limb length {length:.4g} m outside the stroke [{cyl.b2}, {cyl.b1 + cyl.b2}] m"
        )
    dp = 0.5 * (cyl.supply_pressure - cyl.return_pressure)
    return ActuatorLinearisation(
        K_q=params.valve.flow_gain * math.sqrt(dp),
        A1=cyl.area_rod_side,
        A2=cyl.area_cap,
        V1=cyl.area_rod_side * (cyl.b1 + cyl.b2 - length) + cyl.dead_volume_rod,
        V2=cyl.area_cap * (length - cyl.b2) + cyl.dead_volume_cap,
        beta=cyl.bulk_modulus,
        K1=cyl.leakage,
        c=cyl.damping,
        servo_gain=params.valve.max_opening / params.servo_valve.rated_current,
        servo_omega=params.servo_valve.natural_frequency,
        servo_zeta=params.servo_valve.damping_ratio,
        prop_tau=params.proportional_valve.time_constant,
    )


def linear_actuator_from(params: ActuatorParams, length: float) -> ActuatorLinearisation:
    """The same linearisation from the HydraulicActuator FMU's own parameter object (what
    `fmus.hydraulics.table.actuator_parameters(values)` builds from its variables), so a bulk
    modulus, an area or a valve set in an archive reaches the analysis; volumes by
    `ActuatorParams.volumes`."""
    if not params.L_min < length < params.L_max:
        raise ModelError(
            f"linear analysis: limb length {length:.4g} m outside the stroke "
            f"[{params.L_min}, {params.L_max}] m"
        )
    V1, V2 = params.volumes(length)
    return ActuatorLinearisation(
        K_q=params.Ks * math.sqrt(0.5 * (params.ps - params.pr)),
        A1=params.A1,
        A2=params.A2,
        V1=V1,
        V2=V2,
        beta=params.beta,
        K1=params.K1,
        c=params.c,
        servo_gain=params.x_max / params.i_rated,
        servo_omega=params.omega_v,
        servo_zeta=params.zeta_v,
        prop_tau=params.tau_v,
    )


@dataclass(frozen=True)
class LinearModel:
    """Everything the linear analysis needs at one pose."""

    pose: np.ndarray
    M6: np.ndarray  # 6x6 mass matrix (base frame)
    H: np.ndarray  # 6x6
    lengths: np.ndarray  # (6,) m
    actuator: ActuatorLinearisation  # identical limbs: one linearisation at the mean length
    actuators: tuple[ActuatorLinearisation, ...]
    params: PlatformParameters = REFERENCE  # the parameter set the model was built from


def linear_model(
    pose: np.ndarray | None = None,
    geometry: Geometry | None = None,
    params: PlatformParameters = REFERENCE,
    mass_matrix: np.ndarray | None = None,
    top_mass: float | None = None,
    actuator: ActuatorParams | None = None,
) -> LinearModel:
    """Assemble M6 (default: `limb_inclusive_mass_matrix`), H and the actuator linearisations of the
    parameter set `params` (any `PlatformParameters`, e.g. a candidate of a calibration) at `pose`
    (default: the nominal pose) with the top member's mass (payload included) `top_mass` (kg,
    default: params.top.mass; its inertia stays params.top's, as `platform.top_mass` does).
    `actuator`: the HydraulicActuator's parameter object (all six limbs), instead of params' cylinder
    and valves; `linear_model_from_values` builds every argument from an archive's values."""
    geometry = Geometry.from_layout(params.joints) if geometry is None else geometry
    if top_mass is not None:
        if not (math.isfinite(top_mass) and top_mass > 0):
            raise ModelError(f"linear analysis: top_mass must be positive, got {top_mass}")
        params = replace(params, top=replace(params.top, mass=float(top_mass)))
    pose = np.asarray(params.nominal_pose if pose is None else pose, dtype=float)
    kin = inverse_kinematics(geometry, pose)
    M6 = (
        limb_inclusive_mass_matrix(geometry, params, pose) if mass_matrix is None else np.asarray(mass_matrix)
    )
    if M6.shape != (6, 6) or not np.allclose(M6, M6.T, rtol=1e-9, atol=1e-12):
        raise ModelError("linear analysis: mass_matrix must be a symmetric 6x6 matrix")
    if np.min(np.linalg.eigvalsh(M6)) <= 0:
        raise ModelError("linear analysis: mass_matrix must be positive definite")
    if actuator is None:
        def linearise(length: float) -> ActuatorLinearisation:
            return linear_actuator(params, length)
    else:
        def linearise(length: float) -> ActuatorLinearisation:
            return linear_actuator_from(actuator, length)
    acts = tuple(linearise(float(l)) for l in kin.length)
    return LinearModel(
        pose,
        M6,
        jacobian_from_limbs(kin),
        kin.length,
        linearise(float(np.mean(kin.length))),
        acts,
        params,
    )


def linear_model_from_values(
    values: Mapping[str, Mapping[str, object]],
    pose: np.ndarray | None = None,
    platform: str = PLATFORM,
    actuator: str = ACTUATORS[0],
) -> LinearModel:
    """The linear model of the system an archive describes: `values[component]` are its components'
    variable values (studies.scenario_values.read_system(...).values). The parameter objects are the
    ones the FMUs build from those variables: the geometry (`geometry_from_values`), the masses and
    inertias (`rigid_body_parameters`, the PlatformDynamics' mass matrix of eq. 18), the actuator
    (`actuator_parameters` of `values[actuator]`; the six limbs are assumed identical) and, by default,
    the platform's initial pose."""
    from fmus.hydraulics.table import actuator_parameters
    from fmus.platform_dynamics.rigid_body import mass_matrix
    from fmus.platform_dynamics.table import initial_pose, rigid_body_parameters

    pv = values[platform]
    geometry = geometry_from_values(pv)
    pose = initial_pose(pv) if pose is None else np.asarray(pose, dtype=float)
    M6 = mass_matrix(geometry, rigid_body_parameters(pv), pose)
    return linear_model(pose, geometry, mass_matrix=M6, actuator=actuator_parameters(values[actuator]))


# --------------------------------------------------------------------------- full state space
# state: [q (6), twist (6), p1 (6), p2 (6), valve states (12 servo: xs, xs_dot / 6 proportional: xs)]
_Q, _V, _P1, _P2, _X = slice(0, 6), slice(6, 12), slice(12, 18), slice(18, 24), 24


@dataclass(frozen=True)
class ContactLinearisation:
    """A compliant contact linearised in task space: the wrench on the top member is
    -stiffness q - damping twist (6x6 each, base frame, moments about the CoM)."""

    stiffness: np.ndarray
    damping: np.ndarray


def plane_contact_linearisation(stiffness: float, damping: float, normal: np.ndarray,
                                lever: np.ndarray) -> ContactLinearisation:
    """A plane contact of normal stiffness k and damping c (fmus.environment.contact, friction and the
    normal-force clip left out) at a tool point `lever` = R tool from the CoM: with the tool point's
    velocity G twist, G = [I, -r^], the task-space matrices are G^T k n n^T G and G^T c n n^T G."""
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    G = np.hstack([np.eye(3), -_skew(np.asarray(lever, dtype=float))])
    P = G.T @ np.outer(n, n) @ G
    return ContactLinearisation(stiffness * P, damping * P)


def _plant_rows(model: LinearModel, A: np.ndarray, contact: ContactLinearisation | None = None) -> None:
    """Rigid body + cylinder rows of A (valve opening columns are filled by the caller)."""
    H, Minv = model.H, np.linalg.inv(model.M6)
    a1 = np.array([a.A1 for a in model.actuators])
    a2 = np.array([a.A2 for a in model.actuators])
    c = np.array([a.c for a in model.actuators])
    A[_Q, _V] = np.eye(6)
    # M6 dtwist = H F,  F = A2 p2 - A1 p1 - c H^T twist
    A[_V, _P2] = Minv @ H @ np.diag(a2)
    A[_V, _P1] = -Minv @ H @ np.diag(a1)
    A[_V, _V] = -Minv @ H @ np.diag(c) @ H.T
    if contact is not None:  # M6 dtwist += -K_c q - C_c twist
        A[_V, _Q] -= Minv @ contact.stiffness
        A[_V, _V] -= Minv @ contact.damping
    for k, act in enumerate(model.actuators):
        g2, g1 = act.beta / act.V2, act.beta / act.V1
        A[18 + k, _V] = -g2 * act.A2 * H[:, k]
        A[18 + k, 12 + k] += g2 * act.K1
        A[18 + k, 18 + k] += -g2 * act.K1
        A[12 + k, _V] = g1 * act.A1 * H[:, k]
        A[12 + k, 12 + k] += -g1 * act.K1
        A[12 + k, 18 + k] += g1 * act.K1


def _spool_to_pressure(model: LinearModel, A: np.ndarray, col: int, k: int) -> None:
    act = model.actuators[k]
    A[18 + k, col] = act.beta / act.V2 * act.K_q
    A[12 + k, col] = -act.beta / act.V1 * act.K_q


def _force_row(model: LinearModel) -> np.ndarray:
    """Rows mapping the state to the six actuator forces F = A2 p2 - A1 p1 - c Ldot (6 x 24)."""
    C = np.zeros((6, 24))
    for k, act in enumerate(model.actuators):
        C[k, 18 + k] = act.A2
        C[k, 12 + k] = -act.A1
        C[k, _V] = -act.c * model.H[:, k]
    return C


def rate_scheme_state_matrix(model: LinearModel, gains: RateGains) -> np.ndarray:
    """A (36x36) of the rate scheme: servovalves, i = -kp H^T q - kv H^T twist (no saturation)."""
    A = np.zeros((36, 36))
    _plant_rows(model, A)
    for k, act in enumerate(model.actuators):
        xs, xsd = _X + 2 * k, _X + 2 * k + 1
        w2 = act.servo_omega**2
        A[xs, xsd] = 1.0
        A[xsd, xs] = -w2
        A[xsd, xsd] = -2.0 * act.servo_zeta * act.servo_omega
        A[xsd, _Q] = -w2 * act.servo_gain * gains.kp * model.H[:, k]
        A[xsd, _V] = -w2 * act.servo_gain * gains.kv * model.H[:, k]
        _spool_to_pressure(model, A, xs, k)
    return A


def force_scheme_state_matrix(model: LinearModel, gains: ForceGains, force_mode: np.ndarray | None = None,
                              contact: ContactLinearisation | None = None) -> np.ndarray:
    """A (30x30) of the force scheme: proportional valves, xs_cmd = kf (F_des - F) + kv_flow Ldot,
    F_des = -H^-1 (Kp q + Kv twist) (no saturation); in the `force_mode` directions the desired
    wrench (a constant, no pole) replaces Kp q. `contact` adds an environment's stiffness and damping."""
    A = np.zeros((30, 30))
    _plant_rows(model, A, contact)
    Hinv = np.linalg.inv(model.H)
    C_F = _force_row(model)
    Kp = np.asarray(gains.Kp, dtype=float)
    if force_mode is not None:
        Kp = np.where(np.asarray(force_mode, dtype=bool), 0.0, Kp)
    F_des = np.zeros((6, 24))
    F_des[:, _Q] = -Hinv @ np.diag(Kp)
    F_des[:, _V] = -Hinv @ np.diag(gains.Kv)
    for k, act in enumerate(model.actuators):
        xs = _X + k
        A[xs, :24] = gains.kf * (F_des[k] - C_F[k]) / act.prop_tau
        A[xs, _V] += gains.kv_flow * model.H[:, k] / act.prop_tau  # linear: the extending gain
        A[xs, xs] = -1.0 / act.prop_tau
        _spool_to_pressure(model, A, xs, k)
    return A


def conserved_pressure_levels(model: LinearModel, n_states: int) -> np.ndarray:
    """Rows C (6 x n) with C A = 0: sigma_k = V2 p2_k + V1 p1_k + beta (A2 - A1) L_k per limb."""
    C = np.zeros((6, n_states))
    for k, act in enumerate(model.actuators):
        C[k, 18 + k] = act.V2
        C[k, 12 + k] = act.V1
        C[k, _Q] = act.beta * (act.A2 - act.A1) * model.H[:, k]
    return C


def restricted_poles(A: np.ndarray, conserved: np.ndarray) -> np.ndarray:
    """Eigenvalues of A restricted to the invariant subspace {x : conserved x = 0}."""
    N = null_space(conserved)
    return _sorted(eigvals(N.T @ A @ N))


def _rate_law(model: LinearModel, gains: RateGains | ForceGains, force_mode: np.ndarray | None,
              contact: ContactLinearisation | None) -> np.ndarray | None:
    if isinstance(gains, RateGains) and force_mode is None and contact is None:
        return rate_scheme_state_matrix(model, gains)
    return None


def _force_law(model: LinearModel, gains: RateGains | ForceGains, force_mode: np.ndarray | None,
               contact: ContactLinearisation | None) -> np.ndarray | None:
    if isinstance(gains, ForceGains):
        return force_scheme_state_matrix(model, gains, force_mode, contact)
    return None


#: each scheme's linear law: its state matrix, or None for gains (or options) of another scheme
STATE_MATRIX_OF = {Scheme.RATE: _rate_law, Scheme.FORCE: _force_law}


def full_state_matrix(model: LinearModel, scheme: Scheme | str, gains: RateGains | ForceGains,
                      force_mode: np.ndarray | None = None,
                      contact: ContactLinearisation | None = None) -> np.ndarray:
    """The unrestricted state matrix of scheme 'rate' or 'force' (force mode and contact: force only)."""
    law = STATE_MATRIX_OF.get(scheme)
    A = law(model, gains, force_mode, contact) if law is not None else None
    if A is None:
        raise ModelError(
            f"linear analysis: scheme must be 'rate' (RateGains) or 'force' (ForceGains), got {str(scheme)!r}"
        )
    return A


def _spool_rows(scheme: Scheme | str, derivative: int) -> list[int]:
    """The state index of each limb's spool position (`derivative` 0) or of its highest derivative
    (`derivative` -1: where the valve's command enters)."""
    order = Scheme.parse(scheme).valve_order
    return [_X + order * k + (derivative % order) for k in range(6)]


def closed_loop_poles(model: LinearModel, scheme: Scheme | str, gains: RateGains | ForceGains,
                      force_mode: np.ndarray | None = None,
                      contact: ContactLinearisation | None = None) -> np.ndarray:
    """Closed-loop poles (rad/s) of the full linear model of a scheme (rigid body, cylinders, valves),
    optionally with force-mode directions and a contact (force scheme)."""
    A = full_state_matrix(model, scheme, gains, force_mode, contact)
    return restricted_poles(A, conserved_pressure_levels(model, A.shape[0]))


def setpoint_input_matrix(model: LinearModel, scheme: Scheme | str,
                          gains: RateGains | ForceGains) -> np.ndarray:
    """B (n x 6) with x' = A x + B q_d for a pose command q_d (the error fed back is q - q_d).

    The command enters where q does in the position feedback (rate: the servovalve current,
    force: F_des), so B is minus the q columns of that feedback."""
    A = full_state_matrix(model, scheme, gains)
    B = np.zeros((A.shape[0], 6))
    rows = _spool_rows(scheme, -1)
    B[rows, :] = -A[rows, _Q]  # the measured force (C_F) has no q columns: these are the feedback's
    return B


@dataclass(frozen=True)
class StepResponse:
    """Linear response to a pose-command step at t = 0 from rest."""

    t: np.ndarray  # (nt,) s
    q: np.ndarray  # (nt, 6) pose deviation [dp; dtheta] (m, rad)
    spool: np.ndarray  # (nt, 6) spool openings (m)


def step_response(
    model: LinearModel, scheme: Scheme | str, gains: RateGains | ForceGains, step: np.ndarray, t: np.ndarray
) -> StepResponse:
    """The linear closed loop's response to the command step `step` (6,) at times `t` (s >= 0).

    Solved in modal form on the invariant subspace of the conserved pressure levels (the command
    does not change them): z(t) = V diag((e^{lambda t} - 1) / lambda) V^-1 Br step, x = N z. The
    restricted matrix is invertible (no pole at the origin once the pressure levels are removed)."""
    A = full_state_matrix(model, scheme, gains)
    B = setpoint_input_matrix(model, scheme, gains)
    N = null_space(conserved_pressure_levels(model, A.shape[0]))
    lam, V = np.linalg.eig(N.T @ A @ N)
    if np.min(np.abs(lam)) < 1e-9:
        raise ModelError(f"linear analysis ({scheme} scheme): a closed-loop pole at the origin")
    c = np.linalg.solve(V, N.T @ B @ np.asarray(step, dtype=float)) / lam
    t = np.asarray(t, dtype=float)
    spool_cols = _spool_rows(scheme, 0)
    out = (V.T * c[:, None]) @ N.T[:, [*range(6), *spool_cols]]  # modes -> q, spool
    x = np.real((np.exp(np.outer(t, lam)) - 1.0) @ out)
    return StepResponse(t, x[:, :6], x[:, 6:])


# --------------------------------------------------------------------------- pole measures
def _sorted(poles: np.ndarray) -> np.ndarray:
    return poles[np.lexsort((poles.imag, -poles.real))]


def damping_ratios(poles: np.ndarray) -> np.ndarray:
    """zeta = -Re(s)/|s| of each pole (1 for a pole at the origin)."""
    mag = np.abs(poles)
    return np.where(mag > 0, -poles.real / np.where(mag > 0, mag, 1.0), 1.0)


def slowest_pole(poles: np.ndarray) -> complex:
    """The pole with the largest real part (the slowest decaying one)."""
    return complex(poles[np.argmax(poles.real)])


# --------------------------------------------------------------------------- gain proposal
@dataclass(frozen=True)
class GainProposal:
    """A proposed gain set and the full-model poles that justify it."""

    gains: RateGains | ForceGains
    poles: np.ndarray  # full linear model, rad/s
    decay_rate: float  # 1/s: -Re of the slowest pole
    slowest_damping: float  # 1: damping ratio of the slowest pole
    min_damping: float  # 1: smallest damping ratio over all poles


def _proposal(model: LinearModel, scheme: Scheme | str, gains: RateGains | ForceGains) -> GainProposal:
    poles = closed_loop_poles(model, scheme, gains)
    slow = slowest_pole(poles)
    return GainProposal(
        gains,
        poles,
        -slow.real,
        float(damping_ratios(np.array([slow]))[0]),
        float(damping_ratios(poles).min()),
    )


def _best(candidates: list[GainProposal], zeta: float, zeta_min: float, scheme: Scheme | str) -> GainProposal:
    feasible = [
        c for c in candidates if c.decay_rate > 0 and c.slowest_damping >= zeta and c.min_damping >= zeta_min
    ]
    if not feasible:
        raise ModelError(
            f"gain proposal ({scheme} scheme): no grid gains give a slowest pole with damping >= {zeta} "
            f"and every pole with damping >= {zeta_min}"
        )
    return max(feasible, key=lambda c: c.decay_rate)


def place_rigid_body_poles(
    M6: np.ndarray, omega_n: float | tuple[float, ...], zeta: float
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Diagonal Kp, Kv placing each task direction of eq. (8), M6_jj qdd + Kv_j qd + Kp_j q = 0, at
    natural frequency omega_n[j] (rad/s) and damping zeta: Kp_j = M6_jj w_j^2, Kv_j = 2 zeta w_j M6_jj."""
    w = np.broadcast_to(np.asarray(omega_n, dtype=float), (6,))
    if np.any(w <= 0) or not zeta > 0:
        raise ModelError("gain proposal: omega_n and zeta must be positive")
    m = np.diag(np.asarray(M6, dtype=float))
    return tuple(float(v) for v in m * w**2), tuple(float(v) for v in 2.0 * zeta * w * m)


def propose_force_gains(
    model: LinearModel,
    zeta: float = 0.7,
    zeta_min: float = 0.15,
    omega_grid: np.ndarray | None = None,
    kf_grid: np.ndarray | None = None,
    xs_max: float | None = None,
) -> GainProposal:
    """Starting gains of the force scheme.

    For each outer-loop frequency omega_n of the grid, the rigid-body poles of eq. (8) are placed at
    (omega_n, zeta) in every task direction (`place_rigid_body_poles`); for each force-loop gain kf of
    the grid the full linear model (cylinders, proportional valves) is evaluated. The pair with the
    fastest slowest pole whose damping is >= zeta, with no pole less damped than zeta_min, wins.
    `xs_max` (the spool command saturation carried by the gains) defaults to the model's valve.
    """
    xs_max = model.params.valve.max_opening if xs_max is None else xs_max
    omega_grid = np.geomspace(10.0, 400.0, 33) if omega_grid is None else np.asarray(omega_grid, dtype=float)
    if kf_grid is None:
        kf_grid = np.geomspace(1e-2, 1e1, 31) / (model.actuator.prop_tau * model.actuator.force_rate_gain)
    candidates = []
    for w in omega_grid:
        Kp, Kv = place_rigid_body_poles(model.M6, float(w), zeta)
        for kf in kf_grid:
            candidates.append(_proposal(model, Scheme.FORCE, ForceGains(Kp, Kv, float(kf), xs_max)))
    return _best(candidates, zeta, zeta_min, Scheme.FORCE)


def propose_rate_gains(
    model: LinearModel,
    zeta: float = 0.7,
    zeta_min: float = 0.0,
    kp_grid: np.ndarray | None = None,
    kv_ratio_grid: np.ndarray | None = None,
    rated_current: float | None = None,
) -> GainProposal:
    """Starting gains of the rate scheme (same kp, kv for every limb).

    Over a grid of kp (A/m) and kv = ratio kp (A.s/m) the full linear model (cylinders, servovalves)
    is evaluated; the pair with the fastest slowest pole whose damping is >= zeta, with no pole less
    damped than zeta_min (default: merely stable), wins. `rated_current` (the current saturation
    carried by the gains) defaults to the model's servovalve.
    """
    rated_current = model.params.servo_valve.rated_current if rated_current is None else rated_current
    kp_grid = np.geomspace(1e-3, 20.0, 57) if kp_grid is None else np.asarray(kp_grid, dtype=float)
    if kv_ratio_grid is None:
        kv_ratio_grid = np.concatenate([[0.0], np.geomspace(1e-4, 1e-1, 19)])
    candidates = [
        _proposal(model, Scheme.RATE, RateGains(float(kp), float(kp * r), rated_current))
        for kp in kp_grid
        for r in kv_ratio_grid
    ]
    return _best(candidates, zeta, zeta_min, Scheme.RATE)


def scaled_gains(gains: RateGains | ForceGains, factor: float) -> RateGains | ForceGains:
    """Every loop gain times `factor` (rate: kp, kv; force: Kp, Kv, kf); saturations and the flow
    feed-forward unchanged."""
    if isinstance(gains, RateGains):
        return replace(gains, kp=gains.kp * factor, kv=gains.kv * factor)
    return replace(gains, Kp=tuple(factor * k for k in gains.Kp), Kv=tuple(factor * k for k in gains.Kv),
                   kf=gains.kf * factor)


def gain_pencil(
    model: LinearModel, scheme: Scheme | str, gains: RateGains | ForceGains
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(R0, R1, R2) with the restricted state matrix at gains x f equal to R0 + f R1 + f^2 R2, exactly:
    the rate law is linear in kp, kv; the force law has kf x (F_des - F) with F_des linear in Kp, Kv
    (the flow feed-forward, not scaled, is a constant term), so terms in f and f^2. Found from the
    matrices at f = 0, 1, 2."""
    N = null_space(conserved_pressure_levels(model, full_state_matrix(model, scheme, gains).shape[0]))
    A0, A1, A2 = (N.T @ full_state_matrix(model, scheme, scaled_gains(gains, f)) @ N for f in (0.0, 1.0, 2.0))
    R2 = 0.5 * (A2 - 2.0 * A1 + A0)
    return A0, A1 - A0 - R2, R2


def gain_margin(
    model: LinearModel,
    scheme: Scheme | str,
    gains: RateGains | ForceGains,
    factor_max: float = 1e3,
    rel_tol: float = 1e-3,
    allow_unstable: bool = False,
) -> float:
    """The factor by which all loop gains can be multiplied before the linear closed loop loses
    stability (the largest real part of its poles crosses zero); bisection on a log scale.

    Rate scheme: kp and kv scaled; force scheme: Kp, Kv and kf scaled. Returns inf if the loop is
    still stable at `factor_max`. If it is unstable at factor 1: ModelError, or with
    `allow_unstable` the factor (< 1) below which it is stable again (0 if none above 1/factor_max).
    """
    R0, R1, R2 = gain_pencil(model, scheme, gains)

    def stable(f: float) -> bool:
        return bool(np.max(np.linalg.eigvals(R0 + f * R1 + f * f * R2).real) < 0.0)

    if stable(1.0):
        lo, hi = 1.0, 2.0
        while stable(hi):
            lo, hi = hi, 2.0 * hi
            if hi > factor_max:
                return math.inf
    elif allow_unstable:
        lo, hi = 0.5, 1.0
        while not stable(lo):
            lo, hi = 0.5 * lo, lo
            if lo < 1.0 / factor_max:
                return 0.0
    else:
        raise ModelError(f"{scheme} scheme: the closed loop is unstable at the given gains")
    while hi / lo > 1.0 + rel_tol:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def rate_gain_margin(model: LinearModel | None = None) -> float:
    """Gain margin of the default rate-scheme gains at the nominal pose (full linear model)."""
    from fmus.controllers.design.gains import DEFAULT_RATE_GAINS

    return gain_margin(model or linear_model(), Scheme.RATE, DEFAULT_RATE_GAINS)


def flow_feedforward_gain(model: LinearModel | None = None, params: PlatformParameters = REFERENCE,
                          F_hold: float = 0.0, retract: bool = False) -> float:
    """The kv_flow (s) that cancels the force change a limb's motion causes in the linear cylinder:
    dF/dt = beta K_q (A2/V2 + A1/V1) xs - beta (A2^2/V2 + A1^2/V1) Ldot, so xs = kv_flow Ldot with
    kv_flow = stiffness / force_rate_gain (mean limb length of the nominal pose by default).

    Unlike the rest of this module, K_q is taken at the pressure drop the metering lands see at rest
    (equal drops, ps - p2 = p1 - pr, holding F_hold: the actuators' equilibrium start), not at mid
    pressure: with A1 < A2 that drop is 12.4 MPa, not 10.35 MPa, and the flow gain 9 % higher, which
    matters here because any error leaves a damper (or an anti-damper) of (1 - ratio) c_f. A
    retracting limb (`retract`) meters through the other lands, p2 - pr and ps - p1 (8.3 MPa)."""
    act = (model or linear_model()).actuator
    cyl = params.cylinder
    p2 = (F_hold + (cyl.supply_pressure + cyl.return_pressure) * cyl.area_rod_side) / (
        cyl.area_rod_side + cyl.area_cap)
    drop = p2 - cyl.return_pressure if retract else cyl.supply_pressure - p2
    K_q_rest = params.valve.flow_gain * math.sqrt(drop)
    return act.stiffness / act.force_rate_gain * act.K_q / K_q_rest


def force_loop_damping(model: LinearModel | None = None, kf: float | None = None) -> np.ndarray:
    """The task-space damping (6x6, N.s/m ...) the inner force loop (eq. 11, no flow feed-forward)
    puts on the motion at low frequency: a limb moving at Ldot needs a spool opening A Ldot / K_q that
    only a force error Ldot A / (K_q kf) produces, i.e. a damper c_f = stiffness / (force_rate_gain kf)
    per limb, H c_f H^T in task space (the cylinders' viscous damping c is compensated: the load cell
    measures it)."""
    from fmus.controllers.design.gains import DEFAULT_FORCE_GAINS

    model = model or linear_model()
    kf = DEFAULT_FORCE_GAINS.kf if kf is None else kf
    c_f = flow_feedforward_gain(model) / kf
    return c_f * model.H @ model.H.T


# --------------------------------------------------------------------------- sampled contact
def sampled_contact_multipliers(
    model: LinearModel,
    gains: ForceGains,
    contact: ContactLinearisation,
    h: float,
    force_mode: np.ndarray | None = None,
) -> np.ndarray:
    """Eigenvalues (multipliers) of the force scheme in contact as a co-simulation samples it: the
    controller's spool commands and the environment's wrench are computed from the state at t_k and
    held over [t_k, t_k + h) (zero-order hold, as the master exchanges them); the platform, cylinders
    and valves in between are continuous (their own exchange is left continuous here).

    x_{k+1} = (Phi + Gamma K) x_k with Phi = exp(A h), Gamma = int_0^h exp(A s) ds B, A the plant
    without control and contact, B the spool-command and wrench inputs, K their laws. The six
    conserved pressure levels (multiplier 1) are projected out; |multiplier| > 1 is unstable.
    """
    from scipy.linalg import expm

    if not (math.isfinite(h) and h > 0):
        raise ModelError(f"linear analysis: the communication step must be positive, got {h}")
    open_gains = ForceGains((0.0,) * 6, (0.0,) * 6, 0.0, gains.xs_max, 0.0)
    A = force_scheme_state_matrix(model, open_gains)
    closed = force_scheme_state_matrix(model, gains, force_mode)
    n = A.shape[0]
    B = np.zeros((n, 12))
    K = np.zeros((12, n))
    Minv = np.linalg.inv(model.M6)
    for k, act in enumerate(model.actuators):
        B[_X + k, k] = 1.0 / act.prop_tau
        K[k] = (closed[_X + k] - A[_X + k]) * act.prop_tau  # xs_cmd = K x (the law, sampled)
    B[_V, 6:] = Minv  # the environment's wrench on the top member
    K[6:, _Q] = -contact.stiffness
    K[6:, _V] = -contact.damping
    aug = np.zeros((n + 12, n + 12))
    aug[:n, :n], aug[:n, n:] = A, B
    E = expm(aug * h)
    step_map = E[:n, :n] + E[:n, n:] @ K
    return restricted_poles(step_map, conserved_pressure_levels(model, n))


def contact_spectral_radius(model: LinearModel, gains: ForceGains, contact: ContactLinearisation, h: float,
                            force_mode: np.ndarray | None = None) -> float:
    """max |multiplier| of `sampled_contact_multipliers` (> 1: the co-simulation diverges)."""
    return float(np.max(np.abs(sampled_contact_multipliers(model, gains, contact, h, force_mode))))
