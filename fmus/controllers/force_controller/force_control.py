"""Force-based scheme (paper eqs. 6, 10, 11) with gravity feed-forward and end-effector force control
(pure, no FMI).

Errors are MEASURED minus DESIRED, in the base frame:

* position error e_p = p - p_d (m);
* orientation error e_theta = rotation vector of R R_d^T (rad), the rotation that carries the desired
  attitude onto the measured one, about base-frame axes. It is exact for finite angles and reduces to
  E(euler) (euler - euler_d) to first order, i.e. to the plain Euler-angle difference near zero angles;
* twist error edot = [v - v_d; omega - omega_d] (base frame), the time derivative of e to first order.

Commanded wrench (the wrench the limbs apply to the top member, base frame, moment about the CoM):

    w_j = -(Kp_j e_j + Kv_j edot_j)        position-controlled task direction j (eq. 6)
    w_j = w_d_j - Kv_j edot_j              force-controlled direction j (force_mode_j): the desired
                                           force replaces the position term (paper, after eq. 8)

plus, with gravity feed-forward, the estimated load w_ff (see `feedforward`). With w_ff compensating
the weight, w_d is the net wrench the limbs add to the top member, which in static contact equals the
wrench the top member applies to its environment (positive f_d_z pushes up on what is above it).

Limb forces F_des = H^-1 (w + w_ff) (eq. 10; H at the measured pose), so H F_des = w + w_ff; the
inner force loop (eq. 11) gives the proportional valve spool commands
xs = sat(kf (F_des - F_meas), +-xs_max). Where H is badly conditioned (2-norm condition number above
`cond_max`, SI units) the law raises ModelError instead of dividing by a near-zero determinant.

Implementation: the whole law at one instant is one compiled kernel (`_law`, numba through
`fmus.common.jit`, plain Python without numba) over scalar loops: the limb kernel of
`fmus.common.limb_kernel` for H, the log map of R R_d^T (Shepperd's quaternion, scipy's formula), a
one-sided Jacobi SVD for cond(H) and Gaussian elimination with partial pivoting for H^-1 w. The
readable numpy/scipy formulation is the reference in tests/unit/test_controllers_force.py; they
agree to rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from fmus.common import limb_kernel
from fmus.common.errors import ModelError
from fmus.common.jit import jitable, stable_cache_jit
from fmus.common.kinematics import Geometry, forward_kinematics
from fmus.common.limb_kernel import LimbKernel
from fmus.common.linear6 import solve6, solve6_entry
from fmus.common.parameters import REFERENCE
from fmus.common.vocabulary import POSE
from fmus.controllers.force_controller.feedforward import EstimationWindow, GravityEstimator

AXES = POSE

#: the inputs the law kernel checks for finiteness, in its order (status NOT_FINITE + index)
_CHECKED = ("pose", "twist", "pose_d", "twist_d", "F_meas", "Ldot")
OK = 0
ILL_CONDITIONED = 4
NOT_FINITE = 16
_ZEROS6 = np.zeros(6)
_ZEROS6.flags.writeable = False


def _six(name: str, values: object) -> np.ndarray:
    """`values` as a (6,) float array (finiteness is checked by the kernel)."""
    arr = np.asarray(values, dtype=float)
    if arr.shape != (6,):
        raise ModelError(f"force controller: {name} needs six finite values, got {values}")
    return arr


def _vec6(name: str, values: object) -> np.ndarray:
    """`values` as a (6,) float array; ModelError naming `name` unless six finite values."""
    arr = _six(name, values)
    # one float sum is cheaper than np.all(np.isfinite(arr)); an overflowing sum is re-checked
    if not (math.isfinite(float(arr.sum())) or np.all(np.isfinite(arr))):
        raise ModelError(f"force controller: {name} needs six finite values, got {values}")
    return arr


def jacobian_at(geometry: Geometry, pose: np.ndarray) -> np.ndarray:
    """H at `pose` by the limb kernel, as `kinematics.jacobian_H` (equal to rounding)."""
    return LimbKernel(geometry).jacobian(pose)


# ---------------------------------------------------------------- compiled pieces
@stable_cache_jit
def _rotvec(euler, euler_d, out):  # pragma: no cover - compiled
    """Rotation vector (log map, angle in [0, pi]) of R(euler) R(euler_d)^T into out[0:3]."""
    a = np.empty((3, 3))
    d = np.empty((3, 3))
    limb_kernel.rotation(euler[0], euler[1], euler[2], a)
    limb_kernel.rotation(euler_d[0], euler_d[1], euler_d[2], d)
    m = np.empty(9)
    for i in range(3):
        for j in range(3):
            m[3 * i + j] = a[i, 0] * d[j, 0] + a[i, 1] * d[j, 1] + a[i, 2] * d[j, 2]
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]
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
    out[0] = scale * qx
    out[1] = scale * qy
    out[2] = scale * qz


@stable_cache_jit
def _condition(H):  # pragma: no cover - compiled
    """2-norm condition number of a 6x6 H from its singular values (one-sided Jacobi SVD, Hestenes;
    inf when singular)."""
    A = H.copy()
    d = np.empty(6)  # squared column norms, updated with each rotation, recomputed each sweep
    for _ in range(60):
        for j in range(6):
            s = 0.0
            for k in range(6):
                s += A[k, j] * A[k, j]
            d[j] = s
        rotated = False
        for i in range(5):
            for j in range(i + 1, 6):
                c = 0.0
                for k in range(6):
                    c += A[k, i] * A[k, j]
                if c == 0.0 or c * c <= 1e-30 * (d[i] * d[j]):  # |c| <= 1e-15 |a_i| |a_j|
                    continue
                rotated = True
                zeta = (d[j] - d[i]) / (2.0 * c)
                t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                cs = 1.0 / math.sqrt(1.0 + t * t)
                sn = cs * t
                for k in range(6):
                    ai, aj = A[k, i], A[k, j]
                    A[k, i] = cs * ai - sn * aj
                    A[k, j] = sn * ai + cs * aj
                d[i] -= t * c
                d[j] += t * c
        if not rotated:
            break
    smax = 0.0
    smin = math.inf
    for j in range(6):
        s = 0.0
        for k in range(6):
            s += A[k, j] * A[k, j]
        s = math.sqrt(s)
        smax = max(smax, s)
        smin = min(smin, s)
    if not smin > 0.0:
        return math.inf
    return smax / smin


@stable_cache_jit
def _all_finite(v):  # pragma: no cover - compiled
    """Every entry of the vector is finite."""
    total = 0.0
    for k in range(v.shape[0]):
        total += 0.0 * v[k]  # nan for an inf or nan entry, 0 otherwise
    return total == 0.0


@jitable
def direction_wrench(force_mode, wrench_d, Kp, e, Kv, edot, w_ff):  # noqa: ANN001, ANN201
    """Eq. (6) in one task direction: -(Kp e + Kv edot), the desired wrench in place of -Kp e when
    force-controlled (`force_mode`), plus the feed-forward w_ff."""
    stiffness = wrench_d if force_mode else -Kp * e
    return stiffness - Kv * edot + w_ff


@jitable
def spool_command(kf, xs_max, kv_flow, kv_flow_retract, flow, F_des, F_meas, Ldot):  # noqa: ANN001, ANN201
    """Eq. (11) for one limb: sat(kf (F_des - F_meas) + kv Ldot, +-xs_max) (m), kv = kv_flow for
    Ldot > 0, kv_flow_retract otherwise; the flow term only when `flow`."""
    xs = kf * (F_des - F_meas)
    if flow:
        xs = xs + (kv_flow if Ldot > 0.0 else kv_flow_retract) * Ldot
    if xs > xs_max:
        return xs_max
    if xs < -xs_max:
        return -xs_max
    return xs


#: layout of the packed law model (`pack_law`): gains (ForceGains.packed), cond_H_max, force-mode
#: switches (1.0 = force-controlled) and the joint layout p, q (Geometry.limb_layout)
_KP, _KV, _KF, _XS_MAX, _KV_FLOW, _KV_FLOW_RETRACT, _COND_MAX, _MODE, _P, _Q, _SIZE = (
    0, 6, 12, 13, 14, 15, 16, 17, 23, 41, 59)


def pack_law(geometry: Geometry, gains: ForceGains, limits: ConditionLimits,
             force_mode: object | None) -> np.ndarray:
    """Everything constant of the law in one float vector (one kernel argument to unbox)."""
    model = np.empty(_SIZE)
    model[:_COND_MAX] = gains.packed
    model[_COND_MAX] = limits.max
    model[_MODE:_P] = 0.0 if force_mode is None else np.asarray(force_mode, dtype=bool)
    model[_P:_Q], model[_Q:] = geometry.limb_layout
    return model


@stable_cache_jit
def _law(pose_d, twist_d, pose, twist, F_meas, w_ff, wrench_d, Ldot, G, out):  # pragma: no cover - compiled
    """The force scheme at one instant into out (25,): xs [0:6], F_des [6:12], the commanded wrench
    w [12:18], cond(H) [18]; status code (OK, LIMB_TOO_SHORT, ILL_CONDITIONED, NOT_FINITE + index
    into _CHECKED)."""
    flow = G[_KV_FLOW] != 0.0 or G[_KV_FLOW_RETRACT] != 0.0
    if not _all_finite(pose):
        return NOT_FINITE
    if not _all_finite(twist):
        return NOT_FINITE + 1
    if not _all_finite(pose_d):
        return NOT_FINITE + 2
    if not _all_finite(twist_d):
        return NOT_FINITE + 3
    if not _all_finite(F_meas):
        return NOT_FINITE + 4
    if flow and not _all_finite(Ldot):
        return NOT_FINITE + 5
    e = np.empty(6)
    for k in range(3):
        e[k] = pose[k] - pose_d[k]
    rv = np.empty(3)
    _rotvec(pose[3:], pose_d[3:], rv)
    for k in range(3):
        e[3 + k] = rv[k]
    w = np.empty(6)
    for k in range(6):
        w[k] = direction_wrench(G[_MODE + k] != 0.0, wrench_d[k], G[_KP + k], e[k], G[_KV + k],
                                twist[k] - twist_d[k], w_ff[k])
        out[12 + k] = w[k]
    L = np.empty(6)
    H = np.empty((6, 6))
    status = limb_kernel.limb_lengths_and_jacobian(pose, G[_P:_Q], G[_Q:_SIZE], limb_kernel.ZERO_LENGTH, L, H)
    if status != OK:
        return status
    cond = _condition(H)
    out[18] = cond
    if not cond <= G[_COND_MAX]:
        return ILL_CONDITIONED
    F = np.empty(6)
    if not solve6(H, w, F):
        out[18] = math.inf
        return ILL_CONDITIONED
    for k in range(6):
        out[6 + k] = F[k]
        out[k] = spool_command(G[_KF], G[_XS_MAX], G[_KV_FLOW], G[_KV_FLOW_RETRACT], flow, F[k], F_meas[k],
                               Ldot[k])
    return OK


@dataclass(frozen=True)
class ForceGains:
    """Diagonal task-space gains (x, y, z, alpha, beta, gamma) and the force-loop gain."""

    Kp: tuple[float, ...]  # N/m (x, y, z), N.m/rad (alpha, beta, gamma)
    Kv: tuple[float, ...]  # N.s/m, N.m.s/rad
    kf: float  # m/N: spool opening per newton of force error (eq. 11)
    xs_max: float = REFERENCE.valve.max_opening  # m: spool saturation (same as the rate scheme)
    kv_flow: float = 0.0  # s: flow feed-forward, spool opening per m/s of extending limb (0 = eq. 11 alone)
    kv_flow_retract: float = 0.0  # s: the same for a retracting limb (other lands, other pressure drops)

    def __post_init__(self) -> None:
        for name in ("Kp", "Kv"):
            arr = _vec6(name, getattr(self, name))
            if np.any(arr < 0):
                raise ModelError(f"force controller: {name} must be >= 0 on every axis, got {arr.tolist()}")
        if not (math.isfinite(self.kf) and self.kf >= 0):
            raise ModelError(f"force controller: kf must be finite and >= 0, got {self.kf}")
        for name in ("kv_flow", "kv_flow_retract"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ModelError(f"force controller: {name} must be finite and >= 0, got {value}")
        if not (math.isfinite(self.xs_max) and self.xs_max > 0):
            raise ModelError(f"force controller: xs_max must be positive, got {self.xs_max}")

    @cached_property
    def packed(self) -> np.ndarray:
        """[Kp (6), Kv (6), kf, xs_max, kv_flow, kv_flow_retract]: the gains as the law kernel reads them."""
        return np.array([*self.Kp, *self.Kv, self.kf, self.xs_max, self.kv_flow, self.kv_flow_retract],
                        dtype=float)


@dataclass(frozen=True)
class ConditionLimits:
    """Thresholds on the 2-norm condition number of H: warn above `warn`, refuse above `max`."""

    warn: float = 50.0  # reference geometry: 4.4..7 over +-0.3 m heave, 87 at 86 deg yaw
    max: float = 1000.0

    def __post_init__(self) -> None:
        if not (1.0 <= self.warn <= self.max and math.isfinite(self.max)):
            raise ModelError(
                f"force controller: need 1 <= cond_H_warn <= cond_H_max < inf, got {self.warn}, {self.max}"
            )


def orientation_error(euler: np.ndarray, euler_d: np.ndarray) -> np.ndarray:
    """Rotation vector of R(euler) R(euler_d)^T (base frame, rad): measured relative to desired.

    Equal to ``Rotation.from_matrix(R_err).as_rotvec()`` (scipy) to rounding (the kernel's log map)."""
    out = np.empty(3)
    _rotvec(np.asarray(euler, dtype=float), np.asarray(euler_d, dtype=float), out)
    return out


def pose_error(pose: np.ndarray, pose_d: np.ndarray) -> np.ndarray:
    """e = [p - p_d; rotvec(R R_d^T)] (m, rad, base frame)."""
    pose, pose_d = np.asarray(pose, dtype=float), np.asarray(pose_d, dtype=float)
    e = np.empty(6)
    e[:3] = pose[:3] - pose_d[:3]
    e[3:] = orientation_error(pose[3:], pose_d[3:])
    return e


def commanded_wrench(
    gains: ForceGains,
    e: np.ndarray,
    edot: np.ndarray,
    force_mode: np.ndarray | None = None,
    wrench_d: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. (6) per task direction; in force-controlled directions the desired wrench replaces -Kp e
    (`direction_wrench`)."""
    mode = [False] * 6 if force_mode is None else np.asarray(force_mode, dtype=bool).tolist()
    wd = [0.0] * 6 if wrench_d is None else np.asarray(wrench_d, dtype=float).tolist()
    e, edot = np.asarray(e, dtype=float).tolist(), np.asarray(edot, dtype=float).tolist()
    return np.array([direction_wrench(mode[k], wd[k], float(gains.Kp[k]), e[k], float(gains.Kv[k]), edot[k],
                                      0.0) for k in range(6)])


def condition_number(H: np.ndarray) -> float:
    """2-norm condition number of H (6x6; inf when singular), by the kernel's Jacobi SVD."""
    return float(_condition(np.ascontiguousarray(H, dtype=float)))


def limb_forces(H: np.ndarray, wrench: np.ndarray, limits: ConditionLimits) -> tuple[np.ndarray, float]:
    """F = H^-1 wrench and cond(H); ModelError when cond(H) exceeds `limits.max`."""
    H = np.ascontiguousarray(H, dtype=float)
    cond = condition_number(H)
    F = np.empty(6)
    if not (cond <= limits.max and solve6_entry(H, np.ascontiguousarray(wrench, dtype=float), F)):
        raise _ill_conditioned(cond, limits)
    return F, cond


def _ill_conditioned(cond: float, limits: ConditionLimits) -> ModelError:
    return ModelError(
        f"force controller: H is singular or badly conditioned (cond_H = {cond:.4g} > cond_H_max = "
        f"{limits.max:.4g}); refusing to invert it"
    )


def spool_commands(gains: ForceGains, F_des: np.ndarray, F_meas: np.ndarray,
                   Ldot: np.ndarray | None = None) -> np.ndarray:
    """Eq. (11): xs = sat(kf (F_des - F_meas) + kv Ldot, +-xs_max) (m), kv = kv_flow for Ldot > 0,
    kv_flow_retract for Ldot < 0 (`spool_command`).

    The flow feed-forward kv_flow Ldot (measured limb rates) opens the spool for the flow the moving
    limb needs, which eq. 11 alone can only get from a force error: without it the force loop acts on
    the motion like a damper of about A / (K_q kf) per limb (fmus/controllers/design/linear_analysis.py)."""
    flow = gains.kv_flow != 0.0 or gains.kv_flow_retract != 0.0
    rate = _vec6("Ldot", Ldot).tolist() if flow else [0.0] * 6
    F_des, F_meas = np.asarray(F_des, dtype=float).tolist(), np.asarray(F_meas, dtype=float).tolist()
    return np.array([spool_command(gains.kf, gains.xs_max, gains.kv_flow, gains.kv_flow_retract, flow,
                                   F_des[k], F_meas[k], rate[k]) for k in range(6)])


def pose_twist_from_limbs(
    geometry: Geometry, L: np.ndarray, Ldot: np.ndarray, seed_pose: np.ndarray, limits: ConditionLimits
) -> tuple[np.ndarray, np.ndarray]:
    """Measured pose by forward kinematics (Newton from `seed_pose`) and twist = H^-T Ldot."""
    pose = forward_kinematics(geometry, np.asarray(L, dtype=float), seed_pose, max_condition=limits.max)
    H = jacobian_at(geometry, pose)
    cond = condition_number(H)
    if not cond <= limits.max:
        raise ModelError(f"force controller: H singular at the measured pose (cond_H = {cond:.4g})")
    return pose, np.linalg.solve(H.T, np.asarray(Ldot, dtype=float))


class ForceLawOutput(NamedTuple):
    """One evaluation of the force scheme."""

    xs: np.ndarray  # m: spool commands
    F_des: np.ndarray  # N: desired limb forces (PD + force control + feed-forward)
    wrench: np.ndarray  # N, N m: H F_des, the commanded wrench including w_ff
    cond_H: float  # 1: condition number of H at the measured pose


def _run_law(
    model: np.ndarray, gains: ForceGains, limits: ConditionLimits, pose_d: object, twist_d: object,
    pose: object, twist: object, F_meas: object, w_ff: np.ndarray, wrench_d: object, Ldot: object,
) -> ForceLawOutput:
    """The law kernel on checked shapes; its status turned into the usual ModelError."""
    args = [_six(name, v) for name, v in
            (("pose_d", pose_d), ("twist_d", twist_d), ("pose", pose), ("twist", twist), ("F_meas", F_meas))]
    flow = gains.kv_flow != 0.0 or gains.kv_flow_retract != 0.0
    rate = _six("Ldot", Ldot) if flow else _ZEROS6
    wd = _ZEROS6 if wrench_d is None else _six("wrench_d", wrench_d)
    out = np.empty(19)
    status = _law(*args, w_ff, wd, rate, model, out)
    if status != OK:
        _raise(status, out, limits, (pose, twist, pose_d, twist_d, F_meas, Ldot))
    return ForceLawOutput(out[0:6], out[6:12], out[12:18], float(out[18]))


def _raise(status: int, out: np.ndarray, limits: ConditionLimits, inputs: tuple) -> None:
    if status == ILL_CONDITIONED:
        raise _ill_conditioned(float(out[18]), limits)
    if status >= NOT_FINITE:
        k = status - NOT_FINITE
        raise ModelError(f"force controller: {_CHECKED[k]} needs six finite values, got {inputs[k]}")
    limb_kernel.raise_status(status, np.asarray(inputs[0]))


def force_control(
    geometry: Geometry,
    gains: ForceGains,
    limits: ConditionLimits,
    pose_d: np.ndarray,
    twist_d: np.ndarray,
    pose: np.ndarray,
    twist: np.ndarray,
    F_meas: np.ndarray,
    w_ff: np.ndarray | None = None,
    force_mode: np.ndarray | None = None,
    wrench_d: np.ndarray | None = None,
    Ldot: np.ndarray | None = None,
) -> ForceLawOutput:
    """The whole force scheme at one sampling instant (eqs. 10-11 with the options above; `Ldot`,
    the measured limb rates, only for the flow feed-forward)."""
    w = _ZEROS6 if w_ff is None else _six("w_ff", w_ff)
    return _run_law(pack_law(geometry, gains, limits, force_mode), gains, limits, pose_d, twist_d, pose,
                    twist, F_meas, w, wrench_d, Ldot)


@dataclass(frozen=True)
class ForceControlOptions:
    """Switches of the force scheme."""

    gravity_ff: bool = False
    t_ff_start: float = 0.03  # s: estimation window, before the paper's move at 0.1 s
    t_ff_end: float = 0.08  # s
    force_mode: tuple[bool, ...] = (False,) * 6  # per task direction x..gamma
    pose_from_fk: bool = False


class ForceControlLaw:
    """The force scheme with its internal state (weight estimate, forward-kinematics seed).

    `evaluate(t, ...)` is called once per sampling instant with the inputs at that instant: it takes the
    weight estimate's sample and moves the forward-kinematics seed. `evaluate(t, ..., sample=False)`
    is the law at time t with the state as it is (initial outputs, feed-through reads): it changes
    nothing, so it gives what a sampling evaluation at the same time and inputs would output.
    """

    def __init__(
        self,
        geometry: Geometry,
        gains: ForceGains,
        limits: ConditionLimits,
        options: ForceControlOptions,
        seed_pose: np.ndarray,
    ) -> None:
        if len(options.force_mode) != 6:
            raise ModelError("force controller: force_mode needs six switches (x..gamma)")
        self.geometry, self.gains, self.limits, self.options = geometry, gains, limits, options
        self.estimator = (
            GravityEstimator(EstimationWindow(options.t_ff_start, options.t_ff_end))
            if options.gravity_ff
            else None
        )
        self.seed_pose = _vec6("seed pose", seed_pose)
        self.w_ff = np.zeros(6)
        self.limbs = LimbKernel(geometry)  # the law's own kinematics (joint layout of `geometry`)
        self.model = pack_law(geometry, gains, limits, options.force_mode)  # the law kernel's constants

    def measured_pose_twist(
        self, pose: np.ndarray, twist: np.ndarray, L: np.ndarray, Ldot: np.ndarray, move_seed: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """The pose inputs, or (pose_from_fk) forward kinematics of L seeded by the previous pose
        (which becomes the next seed when `move_seed`)."""
        if not self.options.pose_from_fk:
            return _six("pose", pose), _six("twist", twist)  # finiteness: the law kernel
        pose_fk, twist_fk = pose_twist_from_limbs(
            self.geometry, _vec6("L", L), _vec6("Ldot", Ldot), self.seed_pose, self.limits
        )
        if move_seed:
            self.seed_pose = pose_fk
        return pose_fk, twist_fk

    def evaluate(
        self,
        t: float,
        pose_d: np.ndarray,
        twist_d: np.ndarray,
        pose: np.ndarray,
        twist: np.ndarray,
        F_meas: np.ndarray,
        L: np.ndarray | None = None,
        Ldot: np.ndarray | None = None,
        wrench_d: np.ndarray | None = None,
        sample: bool = True,
        step: float | None = None,
    ) -> ForceLawOutput:
        """Measured pose, feed-forward at t (`sample`: take the estimate's sample first, weighted by
        the communication `step` it starts), eqs. (10)-(11)."""
        pose_m, twist_m = self.measured_pose_twist(pose, twist, L, Ldot, move_seed=sample)
        w_ff = self.w_ff
        if self.estimator is not None and sample:
            if self.estimator.takes_sample(t):
                H = self.limbs.jacobian(_vec6("pose", pose_m))
                self.estimator.add(H @ _vec6("F_meas", F_meas), step)
            w_ff = self.w_ff = self.estimator.feedforward(t)
        elif self.estimator is not None:
            w_ff = self.estimator.feedforward(t)
        return _run_law(self.model, self.gains, self.limits, pose_d, twist_d, pose_m, twist_m, F_meas,
                        w_ff, wrench_d, Ldot)
