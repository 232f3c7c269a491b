"""Rate-based scheme (paper eq. 9): independent constant-gain limb length loops (pure, no FMI).

Errors are MEASURED minus DESIRED: e_L = L - L_d, edot_L = Ldot - Ldot_d. The servovalve current is

    i = sat(-kp e_L - kv edot_L, +-rated_current)

so a limb that is too short (e_L < 0) gets a positive current, and a positive current extends the
limb (HydraulicActuator convention). L_d comes from inverse kinematics of the desired pose and
Ldot_d = H(pose_d)^T twist_d (eq. 1).

Implementation: the law at one instant is one compiled kernel (`_law`, numba through
`fmus.common.jit`, plain Python without numba) over the limb kernel of `fmus.common.limb_kernel`;
`RateControlLaw` owns the packed constants of one geometry and gain set. The readable numpy
formulation is the reference in tests/unit/test_controllers_rate.py; they agree to rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmus.common import limb_kernel
from fmus.common.errors import ModelError
from fmus.common.jit import jitable, stable_cache_jit
from fmus.common.kinematics import Geometry, KinematicsError
from fmus.common.parameters import REFERENCE

OK = 0
L_NOT_POSITIVE = 8


@dataclass(frozen=True)
class RateGains:
    """Gains of eq. (9), the same for every limb."""

    kp: float  # A/m: current per metre of limb length error
    kv: float  # A.s/m: current per m/s of limb rate error
    rated_current: float = REFERENCE.servo_valve.rated_current  # A: saturation of the current

    def __post_init__(self) -> None:
        for name in ("kp", "kv"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ModelError(f"rate controller: {name} must be finite and >= 0, got {value}")
        if not (math.isfinite(self.rated_current) and self.rated_current > 0):
            raise ModelError(f"rate controller: rated_current must be positive, got {self.rated_current}")


_NO_GAINS = RateGains(kp=0.0, kv=0.0)


#: layout of the packed law model (`pack_law`): kp, kv, rated current, the joint layout p, q
_KP, _KV, _RATED, _P, _Q, _SIZE = 0, 1, 2, 3, 21, 39


def pack_law(geometry: Geometry, gains: RateGains) -> np.ndarray:
    """The constants of the law in one float vector (one kernel argument to unbox)."""
    model = np.empty(_SIZE)
    model[:_P] = (gains.kp, gains.kv, gains.rated_current)
    model[_P:_Q], model[_Q:] = geometry.limb_layout
    return model


@jitable
def limb_current(kp, kv, rated, L, L_d, Ldot, Ldot_d):  # noqa: ANN001, ANN201
    """Eq. (9) for one limb: i = sat(-kp (L - L_d) - kv (Ldot - Ldot_d), +-rated) (A)."""
    i = -kp * (L - L_d) - kv * (Ldot - Ldot_d)
    if i > rated:
        return rated
    if i < -rated:
        return -rated
    return i


@stable_cache_jit
def _desired(pose_d, twist_d, G, L_d, Ldot_d):  # pragma: no cover - compiled
    """L_d (inverse kinematics) and Ldot_d = H(pose_d)^T twist_d; status code."""
    R = np.empty((3, 3))
    rho = np.empty((3, 6))
    u = np.empty((3, 6))
    status = limb_kernel.limbs(pose_d, G[_P:_Q], G[_Q:_SIZE], limb_kernel.ZERO_LENGTH, 0.0, R, rho, u, L_d)
    if status == OK:
        limb_kernel.rates(twist_d, rho, u, Ldot_d)
    return status


@stable_cache_jit
def _law(pose_d, twist_d, L, Ldot, G, out):  # pragma: no cover - compiled
    """Eq. (9) into out (18,): currents [0:6], L_d [6:12], Ldot_d [12:18]; status code."""
    for k in range(6):
        if L[k] <= 0.0:
            return L_NOT_POSITIVE
    status = _desired(pose_d, twist_d, G, out[6:12], out[12:18])
    if status != OK:
        return status
    kp, kv, rated = G[_KP], G[_KV], G[_RATED]
    for k in range(6):
        out[k] = limb_current(kp, kv, rated, L[k], out[6 + k], Ldot[k], out[12 + k])
    return OK


def _six(name: str, values: object) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.shape != (6,):
        raise ModelError(f"rate controller: {name} needs six values, got {values}")
    return arr


def _raise(status: int, L: np.ndarray, pose_d: np.ndarray) -> None:
    if status == L_NOT_POSITIVE:
        raise ModelError(f"rate controller: measured limb lengths L must be positive, got {L.tolist()}")
    if status == limb_kernel.POSE_NOT_FINITE:
        raise ModelError(f"rate controller: the desired pose is not finite, got {pose_d.tolist()}")
    raise KinematicsError("a limb has zero length: top and base joints coincide")


class RateControlLaw:
    """Eq. (9) for one geometry and gain set; owns its packed constants (`model`)."""

    def __init__(self, geometry: Geometry, gains: RateGains) -> None:
        self.geometry, self.gains = geometry, gains
        self.model = pack_law(geometry, gains)

    def evaluate(self, pose_d: object, twist_d: object, L: object, Ldot: object,
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(currents (A), L_d, Ldot_d) for the desired pose/twist and the measured L, Ldot."""
        pose_d, L = _six("pose_d", pose_d), _six("L", L)
        out = np.empty(18)
        status = _law(pose_d, _six("twist_d", twist_d), L, _six("Ldot", Ldot), self.model, out)
        if status != OK:
            _raise(status, L, pose_d)
        return out[0:6], out[6:12], out[12:18]

    def desired_limbs(self, pose_d: object, twist_d: object) -> tuple[np.ndarray, np.ndarray]:
        """L_d and Ldot_d = H(pose_d)^T twist_d."""
        pose_d = _six("pose_d", pose_d)
        L_d, Ldot_d = np.empty(6), np.empty(6)
        status = _desired(pose_d, _six("twist_d", twist_d), self.model, L_d, Ldot_d)
        if status != OK:
            _raise(status, np.ones(6), pose_d)
        return L_d, Ldot_d


def desired_limbs(
    geometry: Geometry, pose_d: np.ndarray, twist_d: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Desired limb lengths (inverse kinematics) and rates H(pose_d)^T twist_d (to rounding the same
    as `kinematics.inverse_kinematics` + `jacobian_from_limbs`), by the limb kernel."""
    return RateControlLaw(geometry, _NO_GAINS).desired_limbs(pose_d, twist_d)


def rate_law(
    geometry: Geometry,
    gains: RateGains,
    pose_d: np.ndarray,
    twist_d: np.ndarray,
    L: np.ndarray,
    Ldot: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`rate_control` that also returns the L_d, Ldot_d it used: (currents (A), L_d, Ldot_d).

    A `RateControlLaw` held by the caller saves packing the constants on every call."""
    return RateControlLaw(geometry, gains).evaluate(pose_d, twist_d, L, Ldot)


def valve_currents(
    gains: RateGains, L: np.ndarray, Ldot: np.ndarray, L_d: np.ndarray, Ldot_d: np.ndarray
) -> np.ndarray:
    """Eq. (9): i = sat(-kp (L - L_d) - kv (Ldot - Ldot_d)) per limb (A) (`limb_current`)."""
    args = (np.asarray(v, dtype=float).tolist() for v in (L, L_d, Ldot, Ldot_d))
    return np.array([limb_current(gains.kp, gains.kv, gains.rated_current, *limb)
                     for limb in zip(*args, strict=True)])


def rate_control(
    geometry: Geometry,
    gains: RateGains,
    pose_d: np.ndarray,
    twist_d: np.ndarray,
    L: np.ndarray,
    Ldot: np.ndarray,
) -> np.ndarray:
    """The whole rate scheme: desired pose/twist and measured L, Ldot -> six valve currents (A)."""
    return rate_law(geometry, gains, pose_d, twist_d, L, Ldot)[0]
