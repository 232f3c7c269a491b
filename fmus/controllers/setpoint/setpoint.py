"""Desired pose and twist of the top member as a function of time (pure, no FMI).

Pose = [x, y, z, alpha, beta, gamma] (m, rad, Z-Y-X Euler angles), twist = [v; omega] (m/s, rad/s),
both in the base frame (docs/CONVENTIONS.md). The angular velocity is computed from the Euler-angle
rates with `fmus.common.kinematics.omega_from_euler_rates`, so the twist is the true time derivative of
the pose for every profile (not the Euler-angle rates).

Profiles (`SetpointParameters.profile`):

* 0 `STEP`: `pose_0` before `t_start`, `pose_1` from `t_start` on. The twist is zero (the derivative
  of a step is an impulse that a sampled reference cannot carry).
* 1 `SMOOTH`: quintic point-to-point from `pose_0` at `t_start` to `pose_1` at `t_start + duration`,
  s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5: zero velocity and zero acceleration at both ends.
* 2 `SINE`: `pose_0 + amplitude * sin(2 pi frequency (t - t_start) + phase)` per axis from `t_start`
  on, `pose_0` before (with a non-zero phase the reference jumps at `t_start`).

"From `t_start` on" and "at `t_start + duration`" follow `fmus.common.time_rule`: a time within 1 ns
of an edge counts as at it, so accumulated communication times such as 0.09 + 0.01 =
0.09999999999999999 do not delay the step by one communication step.

Implementation: the profiles are written once, `profile_values` (`fmus.common.jit.jitable`, numba
where present, plain Python otherwise) on the parameters packed once per `SetpointParameters`;
`setpoint` (the FMU's) adds omega from the Euler-angle rates, `pose_and_rates` returns the rates.
The time comparisons stay with `fmus.common.time_rule` (done before the call). Independent checks:
finite differences and the analytic profiles in tests/unit/test_setpoint.py, the reference of
fmus/controllers/setpoint/reference/result.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fmus.common.errors import ModelError
from fmus.common.jit import jitable, stable_cache_jit
from fmus.common.parameters import REFERENCE
from fmus.common.time_rule import reached
from fmus.common.vocabulary import POSE

STEP, SMOOTH, SINE = 0, 1, 2
PROFILES = {STEP: "step", SMOOTH: "smooth point-to-point (quintic)", SINE: "sine"}
AXES = POSE

_NOMINAL = tuple(float(v) for v in REFERENCE.nominal_pose)
#: The paper's move: z from 1.400 m to 1.402 m (its (0,0,140.0) -> (0,0,140.2) read as cm).
PAPER_FINAL_POSE = (_NOMINAL[0], _NOMINAL[1], _NOMINAL[2] + 0.002, *_NOMINAL[3:])
PAPER_T_START = 0.1  # s: "the move was commanded at 0.1 s"


def _six(name: str, values: tuple[float, ...] | np.ndarray) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.shape != (6,):
        raise ModelError(f"setpoint: {name} needs six values (x..gamma), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelError(f"setpoint: {name} has non-finite values {arr.tolist()}")
    return arr


@dataclass(frozen=True)
class SetpointParameters:
    """Every value of the three profiles (SI: m, rad, s, Hz)."""

    profile: int = STEP
    pose_0: tuple[float, ...] = _NOMINAL
    pose_1: tuple[float, ...] = PAPER_FINAL_POSE
    t_start: float = PAPER_T_START
    duration: float = 0.05  # s: point-to-point move time (profile SMOOTH)
    amplitude: tuple[float, ...] = (0.0,) * 6  # m, rad (profile SINE)
    frequency: tuple[float, ...] = (1.0,) * 6  # Hz (profile SINE)
    phase: tuple[float, ...] = (0.0,) * 6  # rad (profile SINE)
    _arrays: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.profile not in PROFILES:
            raise ModelError(
                f"setpoint: profile must be one of {sorted(PROFILES)} ({PROFILES}), got {self.profile}"
            )
        if not math.isfinite(self.t_start):
            raise ModelError(f"setpoint: t_start must be finite, got {self.t_start}")
        if self.profile == SMOOTH and not (self.duration > 0 and math.isfinite(self.duration)):
            raise ModelError(
                f"setpoint: duration must be positive for the point-to-point profile, got {self.duration}"
            )
        for name in ("pose_0", "pose_1", "amplitude", "frequency", "phase"):
            self._arrays[name] = _six(name, getattr(self, name))
        if np.any(self._arrays["frequency"] < 0):
            raise ModelError("setpoint: frequency must be >= 0 on every axis")
        for name in ("pose_0", "pose_1"):
            if abs(self._arrays[name][4]) >= 0.5 * math.pi:
                raise ModelError(f"setpoint: {name} beta must be inside (-90, 90) deg (Euler singularity)")

        self._arrays["packed"] = np.concatenate(
            [[float(self.profile), float(self.t_start), float(self.duration)],
             *(self._arrays[n] for n in ("pose_0", "pose_1", "amplitude", "frequency", "phase"))])

    @property
    def packed(self) -> np.ndarray:
        """[profile, t_start, duration, pose_0, pose_1, amplitude, frequency, phase] (33,): the
        parameters as the setpoint kernel reads them (shared, do not modify)."""
        return self._arrays["packed"]

    def array(self, name: str) -> np.ndarray:
        """One of the six-vectors as a (copied) float array."""
        return self._arrays[name].copy()


@jitable
def quintic(tau: float) -> tuple[float, float, float]:
    """s, ds/dtau, d2s/dtau2 of the quintic 10 tau^3 - 15 tau^4 + 6 tau^5, clamped to [0, 1] (the
    powers through pow, as Python's ** computes them)."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    return (
        math.pow(tau, 3.0) * (10.0 - 15.0 * tau + 6.0 * math.pow(tau, 2.0)),
        30.0 * math.pow(tau, 2.0) * math.pow(1.0 - tau, 2.0),
        60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau),
    )


_PROFILE, _T_START, _DURATION, _P0, _P1, _AMP, _FREQ, _PHASE = 0, 1, 2, 3, 9, 15, 21, 27
_BETA_LIMIT = 0.5 * math.pi - 1e-9


@jitable
def profile_values(P, t, started, finished, out):  # noqa: ANN001, ANN201
    """The profile of the packed parameters P at t: the desired pose into out[0:6] and its time
    derivative (Euler-angle rates, not omega) into out[6:12] (`started`: t reached t_start,
    `finished`: t reached t_start + duration, by the time rule)."""
    profile = P[_PROFILE]
    for k in range(6):
        out[k] = P[_P0 + k]
        out[6 + k] = 0.0
    if profile == STEP:
        if started:
            for k in range(6):
                out[k] = P[_P1 + k]
    elif profile == SMOOTH:
        duration = P[_DURATION]
        tau = 0.0 if not started else (1.0 if finished else (t - P[_T_START]) / duration)
        s, ds, _ = quintic(tau)
        for k in range(6):
            delta = P[_P1 + k] - P[_P0 + k]
            out[k] = P[_P0 + k] + s * delta
            out[6 + k] = delta * ds / duration
    elif started:
        for k in range(6):
            w = 2.0 * math.pi * P[_FREQ + k]
            arg = w * (t - P[_T_START]) + P[_PHASE + k]
            amp = P[_AMP + k]
            out[k] = P[_P0 + k] + amp * math.sin(arg)
            out[6 + k] = amp * w * math.cos(arg)


#: `profile_values` as a compiled entry point for Python callers
_profile_entry = stable_cache_jit(profile_values)


def _edges(params: SetpointParameters, t: float) -> tuple[bool, bool]:
    """(t reached t_start, t reached the end of the smooth move), by the time rule."""
    finished = params.profile == SMOOTH and reached(t, params.t_start + params.duration)
    return reached(t, params.t_start), finished


def pose_and_rates(params: SetpointParameters, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Desired pose and its time derivative d(pose)/dt (Euler-angle rates, not omega) at time t."""
    out = np.empty(12)
    _profile_entry(params.packed, float(t), *_edges(params, t), out)
    return out[:6], out[6:]


@stable_cache_jit
def _setpoint(P, t, started, finished, out):  # pragma: no cover - compiled
    """Desired pose into out[0:6] and twist into out[6:12] at t (`profile_values`, then omega from
    the Euler-angle rates); False at the Euler singularity."""
    profile_values(P, t, started, finished, out)
    beta, gamma = out[4], out[5]
    if abs(beta) >= _BETA_LIMIT:
        return False
    # omega = E(euler) euler_rates (kinematics.omega_from_euler_rates)
    ra, rb, rg = out[9], out[10], out[11]
    cb, sb = math.cos(beta), math.sin(beta)
    cg, sg = math.cos(gamma), math.sin(gamma)
    out[9] = cg * cb * ra - sg * rb + 0.0 * rg
    out[10] = sg * cb * ra + cg * rb + 0.0 * rg
    out[11] = -sb * ra + 0.0 * rb + rg
    return True


def setpoint(params: SetpointParameters, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Desired pose [x, y, z, alpha, beta, gamma] and twist [v; omega] (base frame) at time t."""
    if not math.isfinite(t):
        raise ModelError(f"setpoint: time must be finite, got {t}")
    out = np.empty(12)
    if not _setpoint(params.packed, float(t), *_edges(params, t), out):
        raise ModelError(
            f"setpoint: desired beta = {out[4]:.6g} rad reaches the Euler singularity (+-90 deg)"
        )
    return out[:6], out[6:]
