"""What the top member can touch and what can push it (pure, no FMI).

Compliant plane contact (a surface of the environment, e.g. a fixture above the platform):

* plane through ``point`` (base frame) with unit normal ``n`` pointing OUT of the environment into
  free space (a ceiling: n = (0, 0, -1));
* a tool point fixed on the top member, ``r = R_base_top tool`` from its CoM; its position and
  velocity ``s = p + r``, ``sdot = v + omega x r``;
* penetration ``delta = -(s - point) . n`` (> 0 in contact), its rate ``delta_dot = -sdot . n``;
* normal force ``F_n = max(0, k delta + c delta_dot)`` for ``delta > 0``, else 0 (linear spring and
  damper; the clip means the surface pushes, never pulls);
* regularised Coulomb friction on the tangential slip ``v_t = sdot - (sdot . n) n``:
  ``F_t = -mu F_n v_t / sqrt(|v_t|^2 + v_slip^2)``, so ``|F_t| < mu F_n`` always (inside the friction
  cone) and ``|F_t| -> mu F_n`` once ``|v_t| >> v_slip``;
* force on the top member ``F = F_n n + F_t`` at the tool point, i.e. the wrench ``[F; r x F]`` at
  the CoM (base frame). Its power ``F . v + (r x F) . omega = F . sdot``.

Static penetration under a load F along -n: ``delta = F / k``. A mass m on the contact is a damped
oscillator with ``omega_n = sqrt(k / m)`` and damping ratio ``zeta = c / (2 sqrt(k m))``.

Scheduled push (a person, a docking impact): a trapezoidal force pulse at the CoM,
``F_push(t) = magnitude * shape(t) * direction`` with ``shape`` rising linearly from 0 at ``start``
to 1 at ``start + rise``, holding, and falling back to 0 at ``start + duration``; its impulse is
``magnitude * (duration - rise)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmus.common.errors import ModelError
from fmus.common.jit import jitable, stable_cache_jit
from fmus.common.limb_kernel import rotation


def _finite(name: str, value: float, minimum: float | None = None, positive: bool = False) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ModelError(f"parameter {name} must be finite, got {value}")
    if positive and not value > 0.0:
        raise ModelError(f"parameter {name} must be positive, got {value}")
    if minimum is not None and value < minimum:
        raise ModelError(f"parameter {name} must be >= {minimum}, got {value}")
    return value


def _unit(name: str, vector: tuple[float, float, float]) -> np.ndarray:
    v = np.array([_finite(f"{name}_{c}", x) for c, x in zip("xyz", vector, strict=True)])
    norm = float(np.linalg.norm(v))
    if not norm > 0.0:
        raise ModelError(f"parameters {name}_x, {name}_y, {name}_z must not all be zero (a direction)")
    return v / norm


@dataclass(frozen=True)
class PlaneContact:
    """A compliant plane (SI, base frame) and the tool point on the top member (top frame)."""

    point: tuple[float, float, float]  # m: a point of the surface
    normal: tuple[float, float, float]  # 1: out of the environment (normalised here)
    stiffness: float  # N/m, 0 = no contact
    damping: float  # N.s/m
    friction: float  # 1: Coulomb coefficient mu
    v_slip: float  # m/s: slip speed at which friction reaches 1/sqrt(2) of mu F_n
    tool: tuple[float, float, float]  # m: tool point from the top member's CoM, top frame

    def __post_init__(self) -> None:
        object.__setattr__(self, "normal", tuple(_unit("normal", self.normal).tolist()))
        for name in ("point", "tool"):
            values = tuple(_finite(f"{name}_{c}", x) for c, x in zip("xyz", getattr(self, name), strict=True))
            object.__setattr__(self, name, values)
        for name in ("stiffness", "damping", "friction"):
            object.__setattr__(self, name, _finite(name, getattr(self, name), minimum=0.0))
        object.__setattr__(self, "v_slip", _finite("v_slip", self.v_slip, positive=True))

    def damping_ratio(self, mass: float) -> float:
        """zeta = c / (2 sqrt(k m)) of a mass m (kg) on this contact (inf for k = 0)."""
        return math.inf if self.stiffness == 0.0 else self.damping / (2.0 * math.sqrt(self.stiffness * mass))


@dataclass(frozen=True)
class Push:
    """A trapezoidal force pulse at the top member's CoM (SI, base frame)."""

    magnitude: float  # N
    direction: tuple[float, float, float]  # 1 (normalised here)
    start: float  # s
    duration: float  # s
    rise: float  # s: each edge; 0 = a rectangular pulse

    def __post_init__(self) -> None:
        object.__setattr__(self, "magnitude", _finite("push_force", self.magnitude))
        start, duration, rise = pulse_timing(self.start, self.duration, self.rise)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "rise", rise)
        object.__setattr__(self, "direction", tuple(_unit("push", self.direction).tolist()))

    def shape(self, t: float) -> float:
        """0 .. 1: the pulse's time profile."""
        return trapezoid(t, self.start, self.duration, self.rise)

    def force(self, t: float) -> np.ndarray:
        """F_push(t) (3,), N, base frame."""
        return self.magnitude * self.shape(t) * np.asarray(self.direction)

    @property
    def impulse(self) -> float:
        """N s: the integral of the pulse's magnitude."""
        return self.magnitude * (self.duration - self.rise)


def pulse_timing(start: float, duration: float, rise: float,
                 names: tuple[str, str, str] = ("push_start", "push_duration", "push_rise"),
                 ) -> tuple[float, float, float]:
    """Validated (start, duration, rise) of a trapezoidal pulse; errors name the parameters."""
    start = _finite(names[0], start)
    duration = _finite(names[1], duration, minimum=0.0)
    rise = _finite(names[2], rise, minimum=0.0)
    if rise > 0.5 * duration:
        raise ModelError(f"parameter {names[2]} ({rise} s) must be at most half of {names[1]} ({duration} s)")
    return start, duration, rise


@jitable
def trapezoid(t: float, start: float, duration: float, rise: float) -> float:
    """0 before `start`, linear to 1 over `rise`, 1, linear back to 0 at `start + duration`."""
    tau = t - start
    if tau <= 0.0 or tau >= duration:
        return 0.0
    if rise <= 0.0:
        return 1.0
    return min(1.0, tau / rise, (duration - tau) / rise)


@dataclass(frozen=True)
class ContactForce:
    """One evaluation of the contact at a pose and twist."""

    penetration: float  # m (<= 0: no contact, the gap is -penetration)
    penetration_rate: float  # m/s
    normal_force: float  # N, >= 0: what the top member presses the surface with
    friction: np.ndarray  # (3,) N, tangential, on the top member
    force: np.ndarray  # (3,) N on the top member, base frame
    moment: np.ndarray  # (3,) N m about the top member's CoM, base frame
    slip: np.ndarray  # (3,) m/s tangential velocity of the tool point


#: layout of a packed `PlaneContact` (`pack_contact`)
_POINT, _NORMAL, _K, _C, _MU, _VSLIP2, _TOOL = 0, 3, 6, 7, 8, 9, 10
CONTACT_SIZE = 13
#: layout of `contact_equations`' output
PENETRATION, PENETRATION_RATE, NORMAL, FRICTION, FORCE, MOMENT, SLIP = 0, 1, 2, 3, 6, 9, 12
CONTACT_OUTPUTS = 15


def pack_contact(contact: PlaneContact) -> np.ndarray:
    """The validated contact as `contact_equations` reads it (CONTACT_SIZE,)."""
    return np.array([*contact.point, *contact.normal, contact.stiffness, contact.damping,
                     contact.friction, contact.v_slip**2, *contact.tool], dtype=float)


@jitable
def dot3(a, b):  # noqa: ANN001, ANN201
    """a . b of two 3-vectors, summed left to right. Written out rather than np.dot: numba compiles
    np.dot, `@` and np.linalg into calls of scipy's BLAS/LAPACK wrappers, which would make scipy a
    run-time requirement of the FMU (and abort the host process where it is missing)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@jitable
def contact_equations(C, pose, twist, out):  # noqa: ANN001, ANN201
    """The contact of the module docstring for the packed contact C at (pose, twist) into out
    (CONTACT_OUTPUTS,): penetration, its rate, the normal force, friction (3), force (3), moment
    about the CoM (3) and slip (3), base frame; False (out untouched) when pose or twist is not finite."""
    for k in range(6):
        if not (math.isfinite(pose[k]) and math.isfinite(twist[k])):
            return False
    # r = R_base_top tool (limb_kernel.rotation), row by row (dot3)
    R = np.empty((3, 3))
    rotation(pose[3], pose[4], pose[5], R)
    tool = C[_TOOL:_TOOL + 3]
    r = np.empty(3)
    for i in range(3):
        r[i] = dot3(R[i], tool)
    r0, r1, r2 = r[0], r[1], r[2]
    w0, w1, w2 = twist[3], twist[4], twist[5]
    # sdot = v + omega x r
    v = np.empty(3)
    v[0] = twist[0] + (w1 * r2 - w2 * r1)
    v[1] = twist[1] + (w2 * r0 - w0 * r2)
    v[2] = twist[2] + (w0 * r1 - w1 * r0)
    n = C[_NORMAL:_NORMAL + 3]
    d = np.empty(3)
    for i in range(3):
        d[i] = pose[i] + r[i] - C[_POINT + i]
    delta = -dot3(d, n)
    delta_dot = -dot3(v, n)
    slip = np.empty(3)
    for i in range(3):
        slip[i] = v[i] + delta_dot * n[i]
    normal = 0.0
    k = C[_K]
    if delta > 0.0 and k > 0.0:
        normal = max(0.0, k * delta + C[_C] * delta_dot)
    den = math.sqrt(dot3(slip, slip) + C[_VSLIP2])
    gain = -C[_MU] * normal
    out[PENETRATION] = delta
    out[PENETRATION_RATE] = delta_dot
    out[NORMAL] = normal
    for i in range(3):
        fr = gain * slip[i] / den
        out[FRICTION + i] = fr
        out[FORCE + i] = normal * n[i] + fr
        out[SLIP + i] = slip[i]
    f0, f1, f2 = out[FORCE], out[FORCE + 1], out[FORCE + 2]
    out[MOMENT] = r1 * f2 - r2 * f1
    out[MOMENT + 1] = r2 * f0 - r0 * f2
    out[MOMENT + 2] = r0 * f1 - r1 * f0
    return True


#: `contact_equations` as a compiled entry point for Python callers
contact_entry = stable_cache_jit(contact_equations)


def contact_force(contact: PlaneContact, pose: np.ndarray, twist: np.ndarray) -> ContactForce:
    """The contact force and its moment about the CoM for the top member's pose and twist."""
    pose = np.ascontiguousarray(pose, dtype=float)
    twist = np.ascontiguousarray(twist, dtype=float)
    out = np.empty(CONTACT_OUTPUTS)
    if not contact_entry(pack_contact(contact), pose, twist, out):
        raise ModelError(f"environment: pose or twist is not finite ({pose.tolist()}, {twist.tolist()})")
    return ContactForce(float(out[PENETRATION]), float(out[PENETRATION_RATE]), float(out[NORMAL]),
                        out[FRICTION:FORCE].copy(), out[FORCE:MOMENT].copy(), out[MOMENT:SLIP].copy(),
                        out[SLIP:].copy())


@dataclass(frozen=True)
class EnvironmentWrench:
    """The wrench on the top member (base frame, at its CoM) and its parts."""

    wrench: np.ndarray  # (6,) [f; m]: contact + push
    contact: ContactForce
    push: np.ndarray  # (3,) N


def environment_wrench(contact: PlaneContact, push: Push, t: float, pose: np.ndarray,
                       twist: np.ndarray) -> EnvironmentWrench:
    """Contact plus scheduled push at time t: the external wrench the platform's top member feels."""
    c = contact_force(contact, pose, twist)
    p = push.force(t)
    return EnvironmentWrench(np.concatenate([c.force + p, c.moment]), c, p)
