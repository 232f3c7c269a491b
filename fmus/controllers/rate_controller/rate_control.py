"""Rate-based scheme (paper eq. 9): independent constant-gain limb length loops (pure, no FMI).

Errors are MEASURED minus DESIRED: e_L = L - L_d, edot_L = Ldot - Ldot_d. The servovalve current is

    i = sat(-kp e_L - kv edot_L, +-rated_current)

so a limb that is too short (e_L < 0) gets a positive current, and a positive current extends the
limb (HydraulicActuator convention). L_d comes from inverse kinematics of the desired pose and
Ldot_d = H(pose_d)^T twist_d (eq. 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmus.common.errors import ModelError
from fmus.common.kinematics import Geometry
from fmus.common.parameters import REFERENCE
from fmus.controllers import kernels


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


_LIMBS: list = [None, None]  # one-entry cache: [geometry, its kernels.LimbGeometry]


def desired_limbs(
    geometry: Geometry, pose_d: np.ndarray, twist_d: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Desired limb lengths (inverse kinematics) and rates H(pose_d)^T twist_d.

    Same as `kinematics.inverse_kinematics` + `jacobian_from_limbs` (to rounding), through the
    cheap `kernels.LimbGeometry`."""
    if _LIMBS[0] is not geometry:
        _LIMBS[:] = [geometry, kernels.LimbGeometry(geometry)]
    L_d, H = _LIMBS[1].limbs_and_jacobian(np.asarray(pose_d, dtype=float))
    return L_d, np.asarray(twist_d, dtype=float) @ H


def rate_law(
    geometry: Geometry,
    gains: RateGains,
    pose_d: np.ndarray,
    twist_d: np.ndarray,
    L: np.ndarray,
    Ldot: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`rate_control` that also returns the L_d, Ldot_d it used: (currents (A), L_d, Ldot_d)."""
    L = np.asarray(L, dtype=float)
    if L.min() <= 0:
        raise ModelError(f"rate controller: measured limb lengths L must be positive, got {L.tolist()}")
    L_d, Ldot_d = desired_limbs(geometry, pose_d, twist_d)
    return valve_currents(gains, L, Ldot, L_d, Ldot_d), L_d, Ldot_d


def valve_currents(
    gains: RateGains, L: np.ndarray, Ldot: np.ndarray, L_d: np.ndarray, Ldot_d: np.ndarray
) -> np.ndarray:
    """Eq. (9): i = sat(-kp (L - L_d) - kv (Ldot - Ldot_d)) per limb (A)."""
    e_L = np.asarray(L, dtype=float) - np.asarray(L_d, dtype=float)
    edot_L = np.asarray(Ldot, dtype=float) - np.asarray(Ldot_d, dtype=float)
    return np.clip(-gains.kp * e_L - gains.kv * edot_L, -gains.rated_current, gains.rated_current)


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
