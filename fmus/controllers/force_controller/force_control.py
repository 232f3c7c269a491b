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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmus.common.errors import ModelError
from fmus.common.kinematics import Geometry, forward_kinematics
from fmus.common.parameters import REFERENCE
from fmus.controllers import kernels
from fmus.controllers.force_controller.feedforward import EstimationWindow, GravityEstimator

AXES = ("x", "y", "z", "alpha", "beta", "gamma")


def _vec6(name: str, values: object) -> np.ndarray:
    return kernels.finite6(name, values, "force controller")


_LIMBS: list = [None, None]  # one-entry cache: [geometry, its kernels.LimbGeometry]


def _limb_geometry(geometry: Geometry) -> kernels.LimbGeometry:
    if _LIMBS[0] is not geometry:
        _LIMBS[:] = [geometry, kernels.LimbGeometry(geometry)]
    return _LIMBS[1]


def jacobian_at(geometry: Geometry, pose: np.ndarray) -> np.ndarray:
    """H at `pose`, as `kinematics.jacobian_H` (equal to rounding) without its per-call overhead."""
    return _limb_geometry(geometry).limbs_and_jacobian(np.asarray(pose, dtype=float))[1]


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

    Equal to ``Rotation.from_matrix(R_err).as_rotvec()`` (scipy) to rounding, computed by the
    scalar log map of `fmus.controllers.kernels` (scipy's per-call cost dominated the law)."""
    return kernels.orientation_error(euler, euler_d)


def pose_error(pose: np.ndarray, pose_d: np.ndarray) -> np.ndarray:
    """e = [p - p_d; rotvec(R R_d^T)] (m, rad, base frame)."""
    pose, pose_d = np.asarray(pose, dtype=float), np.asarray(pose_d, dtype=float)
    e = np.empty(6)
    e[:3] = pose[:3] - pose_d[:3]
    e[3:] = kernels.orientation_error(pose[3:], pose_d[3:])
    return e


def commanded_wrench(
    gains: ForceGains,
    e: np.ndarray,
    edot: np.ndarray,
    force_mode: np.ndarray | None = None,
    wrench_d: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. (6) per task direction; in force-controlled directions the desired wrench replaces -Kp e."""
    Kp, Kv = np.asarray(gains.Kp, dtype=float), np.asarray(gains.Kv, dtype=float)
    stiffness_term = -Kp * np.asarray(e, dtype=float)
    if force_mode is not None:
        mode = np.asarray(force_mode, dtype=bool)
        if mode.any():
            wd = np.zeros(6) if wrench_d is None else np.asarray(wrench_d, dtype=float)
            stiffness_term = np.where(mode, wd, stiffness_term)
    return stiffness_term - Kv * np.asarray(edot, dtype=float)


def condition_number(H: np.ndarray) -> float:
    """2-norm condition number of H (inf when singular)."""
    return kernels.condition_number(H)


def limb_forces(H: np.ndarray, wrench: np.ndarray, limits: ConditionLimits) -> tuple[np.ndarray, float]:
    """F = H^-1 wrench and cond(H); ModelError when cond(H) exceeds `limits.max`."""
    cond = condition_number(H)
    if not cond <= limits.max:
        raise ModelError(
            f"force controller: H is singular or badly conditioned (cond_H = {cond:.4g} > cond_H_max = "
            f"{limits.max:.4g}); refusing to invert it"
        )
    return np.linalg.solve(H, wrench), cond


def spool_commands(gains: ForceGains, F_des: np.ndarray, F_meas: np.ndarray,
                   Ldot: np.ndarray | None = None) -> np.ndarray:
    """Eq. (11): xs = sat(kf (F_des - F_meas) + kv Ldot, +-xs_max) (m), kv = kv_flow for Ldot > 0,
    kv_flow_retract for Ldot < 0.

    The flow feed-forward kv_flow Ldot (measured limb rates) opens the spool for the flow the moving
    limb needs, which eq. 11 alone can only get from a force error: without it the force loop acts on
    the motion like a damper of about A / (K_q kf) per limb (fmus/controllers/design/linear_analysis.py)."""
    xs = gains.kf * (np.asarray(F_des, dtype=float) - np.asarray(F_meas, dtype=float))
    if gains.kv_flow != 0.0 or gains.kv_flow_retract != 0.0:
        rate = _vec6("Ldot", Ldot)
        xs = xs + np.where(rate > 0.0, gains.kv_flow, gains.kv_flow_retract) * rate
    return np.clip(xs, -gains.xs_max, gains.xs_max)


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


@dataclass(frozen=True)
class ForceLawOutput:
    """One evaluation of the force scheme."""

    xs: np.ndarray  # m: spool commands
    F_des: np.ndarray  # N: desired limb forces (PD + force control + feed-forward)
    wrench: np.ndarray  # N, N m: H F_des, the commanded wrench including w_ff
    cond_H: float  # 1: condition number of H at the measured pose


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
    pose, twist = _vec6("pose", pose), _vec6("twist", twist)
    e = pose_error(pose, _vec6("pose_d", pose_d))
    edot = twist - _vec6("twist_d", twist_d)
    w = commanded_wrench(gains, e, edot, force_mode, wrench_d)
    if w_ff is not None:
        w = w + np.asarray(w_ff, dtype=float)
    H = jacobian_at(geometry, pose)
    F_des, cond = limb_forces(H, w, limits)
    return ForceLawOutput(spool_commands(gains, F_des, _vec6("F_meas", F_meas), Ldot), F_des, w, cond)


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

    def measured_pose_twist(
        self, pose: np.ndarray, twist: np.ndarray, L: np.ndarray, Ldot: np.ndarray, move_seed: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """The pose inputs, or (pose_from_fk) forward kinematics of L seeded by the previous pose
        (which becomes the next seed when `move_seed`)."""
        if not self.options.pose_from_fk:
            return _vec6("pose", pose), _vec6("twist", twist)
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
    ) -> ForceLawOutput:
        """Measured pose, feed-forward at t (`sample`: take the estimate's sample first), eqs. (10)-(11)."""
        pose_m, twist_m = self.measured_pose_twist(pose, twist, L, Ldot, move_seed=sample)
        F_meas = _vec6("F_meas", F_meas)
        w_ff = self.w_ff
        if self.estimator is not None and sample:
            H = jacobian_at(self.geometry, pose_m)
            w_ff = self.w_ff = self.estimator.update(t, H @ F_meas)
        elif self.estimator is not None:
            w_ff = self.estimator.feedforward(t)
        return force_control(
            self.geometry,
            self.gains,
            self.limits,
            pose_d,
            twist_d,
            pose_m,
            twist_m,
            F_meas,
            w_ff,
            np.asarray(self.options.force_mode, dtype=bool),
            wrench_d,
            Ldot,
        )
